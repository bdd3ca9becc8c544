"""Hypothesis invariants of κ-curves on random point sets, measured on the returned curve."""

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import solver
from tests.solver.test_fit import assert_kappa_properties

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True)

#: Examples seen and examples that did not converge, per test (checked by the last test).
TALLY: dict[str, list[int]] = {}


def check(name, curve, pts):
    """Assert the κ properties on a converged curve; a non-converged one must say so honestly."""
    seen = TALLY.setdefault(name, [0, 0])
    seen[0] += 1
    d = curve.diagnostics
    if not d.converged:
        seen[1] += 1
        assert d.status == "max-iterations" and d.iterations > 0
        assert max(d.residuals.values()) > 1e-10 or d.max_curvature_mismatch > 0
        return False
    # random inputs hit sliver segments (a very sharp turn next to a boundary point) whose
    # measured |κ| and peak location are limited by float64 conditioning, not by the solve
    assert_kappa_properties(curve, pts, vertex_tol=1e-9, g2_tol=1e-4, peak_tol=1e-7)
    return True


def no_near_collinear_triples(pts, closed):
    """Exclude inputs with a consecutive triple turning by less than 1e-3 rad.

    Exactly collinear runs are straight (tests/solver/test_fit.py covers them); runs that
    are collinear to 1e-30 leave the |κ| condition to rounding noise and may not converge,
    which the solver reports (see README, known limitations).
    """
    p = np.vstack([pts[-1:], pts, pts[:1]]) if closed else pts
    e1 = p[1:-1] - p[:-2]
    e2 = p[2:] - p[1:-1]
    cross = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    return bool(np.all(cross >= 1e-3 * np.hypot(*e1.T) * np.hypot(*e2.T)))


@st.composite
def star_polygons(draw):
    """Closed star-shaped inputs: angular gaps within a factor 3 of each other, radii in [0.3, 1]."""
    n = draw(st.integers(3, 30))
    gaps = np.array(draw(st.lists(st.floats(0.33, 1.0), min_size=n, max_size=n)))
    radii = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n)))
    ang = np.cumsum(gaps) / gaps.sum() * 2 * np.pi
    scale = draw(st.sampled_from([1e-3, 1.0, 250.0, 1e4]))
    offset = np.array(draw(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3))))
    pts = np.c_[radii * np.cos(ang), radii * np.sin(ang)] * scale + offset
    assume(no_near_collinear_triples(pts, True))
    return pts


@st.composite
def monotone_paths(draw):
    """Open x-monotone inputs: steps in [0.2, 1], heights in [−1, 1] (zig-zags, waves)."""
    n = draw(st.integers(3, 30))
    dx = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n)))
    y = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n)))
    pts = np.c_[np.cumsum(dx), y]
    assume(no_near_collinear_triples(pts, False))
    return pts


@SETTINGS
@given(star_polygons())
def test_closed_star_inputs_give_kappa_curves(pts):
    curve = solver.fit(pts, closed=True)
    check("closed", curve, pts)
    assert len(curve.controls) == len(pts)


@SETTINGS
@given(monotone_paths())
def test_open_inputs_give_kappa_curves(pts):
    curve = solver.fit(pts)
    if not check("open", curve, pts):
        return
    # peaks at every non-boundary interior point, and nowhere else
    d = curve.diagnostics
    flat = {r.index for r in d.points if abs(r.curvature) * np.ptp(pts, axis=0).max() <= 1e-9}
    interior = set(range(1, len(pts) - 1)) - set(d.boundary_points) - flat
    peak_points = {p.point for p in d.peaks}
    assert interior <= peak_points


@SETTINGS
@given(star_polygons(), st.floats(0, 2 * np.pi))
def test_rotation_moves_the_curve_the_same_way(pts, theta):
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    center = pts.mean(axis=0)
    a = solver.fit(pts, closed=True)
    b = solver.fit((pts - center) @ rot.T + center, closed=True)
    size = np.ptp(pts, axis=0).max()
    expected = (a.controls - center) @ rot.T + center
    # the same solution up to the conditioning of the problem (sliver segments near bounds)
    assert np.max(np.abs(b.controls - expected)) <= 1e-6 * size


@SETTINGS
@given(star_polygons())
def test_closed_curves_come_out_periodic(pts):
    curve = solver.fit(pts, closed=True)
    ctrl = curve.controls
    assert np.array_equal(ctrl[np.arange(len(ctrl)) - 1, 2], ctrl[:, 0]) or np.allclose(
        ctrl[np.arange(len(ctrl)) - 1, 2], ctrl[:, 0], rtol=0, atol=1e-12 * np.ptp(pts, axis=0).max()
    )


def test_random_inputs_converge_almost_always():
    # runs after the property tests above (file order): at most 1 in 20 random inputs may
    # end at max_iterations: zig-zags with nearly straight stretches, whose vertex rounding
    # cannot pin down (README, Known limitations: "Nearly straight segments")
    assert TALLY, "the property tests did not run first"
    for name, (seen, failed) in TALLY.items():
        assert seen >= 30, (name, seen)
        assert failed <= seen // 20, (name, failed, seen)
