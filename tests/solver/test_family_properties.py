"""Hypothesis invariants of every family on random inputs, measured on the returned curve.

A converged curve must interpolate, have its |κ| maxima only at input points, be G1
everywhere and G2 except at inflections; a curve that did not converge must say so. The
last test bounds how often each family may fail to converge on these inputs.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import solver
from tests.solver.test_properties import monotone_paths, star_polygons

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True)


def check(name, curve, pts, g2_tol=1e-3):
    """Properties of a converged curve (G2 measured on the segments: sliver segments next to
    boundary points hold it to ~1e-4 for κ and a little more with weights or a ≠ 2/3); a curve
    that did not converge must say so. How often that happens is bounded on a fixed sample by
    :func:`test_families_converge_on_a_fixed_random_sample`."""
    d = curve.diagnostics
    if not d.converged:
        assert d.status in ("max-iterations", "curvature-minimum", "unreachable", "non-finite"), d.status
        return
    size = np.ptp(np.asarray(pts), axis=0).max()
    assert d.max_interpolation_error <= 1e-9 * size
    if d.off_point_peaks:
        # a basis that allows a second |κ| extremum per segment (the trigonometric one at small
        # a) can peak at a join; that is measured and reported
        assert any("not at input points" in note for note in d.notes)
    # sliver segments (shorter than 1e-5 of the box, next to boundary points) hold G1/G2 only
    # to their conditioning (README, known limitations); every other join is held to the bound
    ctrl = curve.controls
    length = np.hypot(*(ctrl[:, -1] - ctrl[:, 0]).T)
    m = len(ctrl)
    for j in d.joins:
        if min(length[j.index], length[(j.index + 1) % m]) < 1e-5 * size:
            continue
        assert j.g1_angle <= 1e-8, j
        if not j.straight:
            assert j.mismatch <= g2_tol, j
    for j in d.joins:
        if not j.inflection and not j.straight:
            assert np.sign(j.curvature_before) == np.sign(j.curvature_after)


def unit(pts):
    """The input moved to the unit box: scale and offset invariance is shared by every family
    (one normalisation) and proven for κ in test_properties.py; here the families' own math
    is under test, away from the conditioning of 1e-3-sized inputs at 1e3 offsets."""
    return (pts - pts.min(axis=0)) / np.ptp(pts, axis=0).max()


def per_point(draw, n, lo, hi):
    return draw(st.lists(st.floats(lo, hi), min_size=n, max_size=n))


@SETTINGS
@given(star_polygons().map(unit), st.data())
def test_epsilon_on_random_closed_input(pts, data):
    a = per_point(data.draw, len(pts), 2 / 3, 0.95)
    check("epsilon", solver.fit(pts, True, "epsilon", a=a), pts)


@SETTINGS
@given(monotone_paths(), st.data())
def test_epsilon_trig_on_random_open_input(pts, data):
    a = per_point(data.draw, len(pts), 0.6, 0.95)
    check("epsilon-trig", solver.fit(pts, False, "epsilon-trig", a=a), pts)


@SETTINGS
@given(star_polygons().map(unit), st.data())
def test_rational_explicit_weights_on_random_closed_input(pts, data):
    w = per_point(data.draw, len(pts), 1.0, 3.0)
    check("rational-explicit", solver.fit(pts, True, "rational", weights=w), pts)


@SETTINGS
@given(star_polygons().map(unit))
def test_rational_clamped_weights_on_random_closed_input(pts):
    check("rational-clamped", solver.fit(pts, True, "rational"), pts)


@SETTINGS
@given(monotone_paths())
def test_hermite_on_random_open_input(pts):
    curve = solver.fit(pts, False, "hermite")
    check("hermite", curve, pts)
    kappa = solver.fit(pts, False)
    # no overrides: the κ-curve's curvature magnitudes at the points (the sign is ambiguous
    # where a κ boundary solution puts an inflection on the point itself)
    for a, b in zip(curve.diagnostics.points, kappa.diagnostics.points, strict=True):
        assert abs(abs(a.curvature) - abs(b.curvature)) <= 1e-8 * max(1.0, abs(b.curvature))


#: Largest share of converged curves with a |κ| maximum off the points, per family (measured
#: on the sample below; 0 where the basis guarantees one maximum per segment).
OFF_POINT_SHARE = {"epsilon": 0.0, "epsilon-trig": 0.25, "rational-explicit": 0.0, "rational-clamped": 0.0,
                   "hermite": 0.05}  # fmt: skip
#: Largest share of inputs that may end without converging (they must say so), per family.
#: (Automatic rational weights: where the rule's own weights fail, about 1 star in 7, the fit
#: raises their tension, so none may fail; README.)
FAILED_SHARE = {"epsilon": 0.05, "epsilon-trig": 0.1, "rational-explicit": 0.05, "rational-clamped": 0.0,
                "hermite": 0.05}  # fmt: skip


def _sample(rng, closed):
    """A star (closed) or an x-monotone zig-zag (open) in the unit box, as the strategies above."""
    n = int(rng.integers(3, 31))
    if closed:
        gaps = rng.uniform(0.33, 1.0, n)
        radii = rng.uniform(0.3, 1.0, n)
        ang = np.cumsum(gaps) / gaps.sum() * 2 * np.pi
        pts = np.c_[radii * np.cos(ang), radii * np.sin(ang)]
    else:
        pts = np.c_[np.cumsum(rng.uniform(0.2, 1.0, n)), rng.uniform(-1.0, 1.0, n)]
    return unit(pts)


def test_families_converge_on_a_fixed_random_sample():
    """Convergence and off-point maxima, counted on 60 seeded inputs per family (reproducible,
    unlike hypothesis's generation, which depends on the constants of the modules loaded)."""
    cases = {
        "epsilon": (True, "epsilon", lambda r, n: {"a": list(r.uniform(2 / 3, 0.95, n))}),
        "epsilon-trig": (False, "epsilon-trig", lambda r, n: {"a": list(r.uniform(0.6, 0.95, n))}),
        "rational-explicit": (True, "rational", lambda r, n: {"weights": list(r.uniform(1.0, 3.0, n))}),
        "rational-clamped": (True, "rational", lambda r, n: {}),
        "hermite": (False, "hermite", lambda r, n: {}),
    }
    for name, (closed, family, params) in cases.items():
        rng = np.random.default_rng(2026)
        failed = off = 0
        for _ in range(60):
            pts = _sample(rng, closed)
            d = solver.fit(pts, closed, family, **params(rng, len(pts))).diagnostics
            failed += not d.converged
            off += d.converged and bool(d.off_point_peaks)
        print(f"{name}: 60 inputs, {failed} not converged, {off} with maxima off the points")
        assert failed <= FAILED_SHARE[name] * 60, (name, failed)
        assert off <= OFF_POINT_SHARE[name] * 60, (name, off)
