"""The compiled quadratic paths of the diagnostics agree with the general ones they shortcut."""

from __future__ import annotations

import numpy as np
import pytest

import solver
from solver import diagnostics as dg
from solver.segments import SegmentSet


def _elevated(quadratic: np.ndarray) -> np.ndarray:
    """The same segments as cubic Béziers (degree elevation: the general path measures them)."""
    q0, c, q2 = quadratic[:, 0], quadratic[:, 1], quadratic[:, 2]
    return np.stack([q0, q0 + 2.0 * (c - q0) / 3.0, q2 + 2.0 * (c - q2) / 3.0, q2], axis=1)


def _layout_reference(
    m: int, seg: np.ndarray, t: np.ndarray, grid: np.ndarray
) -> tuple[list[int], list[float]]:
    segs: list[int] = []
    ts: list[float] = []
    for s in range(m):
        values = sorted(set(grid.tolist()) | set(t[seg == s].tolist()))
        segs += [s] * len(values)
        ts += values
    return segs, ts


@pytest.mark.parametrize("seed", range(20))
def test_sample_layout_merges_the_grid_and_the_points_in_order(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 12))
    n = int(rng.integers(0, 3 * m))
    seg = rng.integers(0, m, n).astype(np.int64)
    t = rng.choice(np.r_[rng.random(n), 0.0, 1.0, 0.5, 0.25], n)  # exact grid values too
    grid = np.linspace(0.0, 1.0, int(rng.integers(2, 20)))
    segs, ts = dg._sample_layout(m, seg, t, grid)
    ref_segs, ref_ts = _layout_reference(m, seg, t, grid)
    assert segs.tolist() == ref_segs and ts.tolist() == ref_ts


@pytest.mark.parametrize("closed", [True, False])
@pytest.mark.parametrize("seed", range(12))
def test_quadratic_peaks_match_the_general_search_on_the_same_curve(seed: int, closed: bool) -> None:
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(5, 30))
    angle = np.sort(rng.random(n)) * 2 * np.pi
    radius = 1.0 + 0.6 * rng.random(n)
    pts = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)]) * 50.0
    curve = solver.fit(pts, closed=closed)
    assert curve.kinds[0] == "quadratic"
    seg = np.ascontiguousarray(curve.segment_of_point, np.int64)
    t = np.ascontiguousarray(curve.t_of_point, np.float64)
    scale = float(np.max(pts.max(axis=0) - pts.min(axis=0)))
    labels = np.arange(n)
    args = (pts, seg, t, 64, scale, 1e-6, labels)
    fast = dg.find_peaks(SegmentSet(curve.controls, None, None), closed, *args)
    general = dg.find_peaks(SegmentSet(_elevated(curve.controls), None, None), closed, *args)
    assert len(fast) == len(general) > 0
    for a, b in zip(fast, general, strict=True):
        assert a.point == b.point
        assert abs(a.u - b.u) < 1e-7
        assert np.hypot(a.location[0] - b.location[0], a.location[1] - b.location[1]) < 1e-6 * scale
        assert abs(a.curvature - b.curvature) <= 1e-7 * abs(b.curvature)
        assert abs(a.distance - b.distance) < 1e-8
    # the plateau test (no quadratic arc has constant |κ|) agrees with the general one too
    for ss in (SegmentSet(curve.controls, None, None), SegmentSet(_elevated(curve.controls), None, None)):
        assert not dg.plateau_maxima(ss, closed, seg).any()


def test_a_circle_of_rational_arcs_is_a_plateau_everywhere() -> None:
    """The general plateau path (not the compiled one) sees constant |κ| at every point."""
    k = np.arange(8) * np.pi / 4
    pts = np.column_stack([np.cos(k), np.sin(k)]) * 10.0
    curve = solver.fit(pts, True, "rational", weights="half-angle")
    assert curve.basis is not None
    assert dg.plateau_maxima(curve.segment_set, True, np.ascontiguousarray(curve.segment_of_point)).all()


@pytest.mark.parametrize("family", ["cubic", "trig", "rational"])
def test_peak_refinement_finds_the_maximum_of_curvature_in_each_bracket(family):
    """The compiled Illinois refinement (diagnostics._refine): in every bracket where d|κ|/dt
    goes from + to −, the returned t has |κ| at least that of the bracket's ends and of a
    dense scan of the bracket (to 1e-9 relative), and it is the numpy loop's t bit for bit."""
    from solver import bases, diagnostics
    from solver.segments import SegmentSet

    rng = np.random.default_rng(11)
    m = 12
    if family == "cubic":
        ss = SegmentSet(rng.normal(size=(m, 4, 2)))
    else:
        code = bases.TRIG if family == "trig" else bases.RATIONAL
        shapes = rng.uniform(0.55, 0.95, m) if family == "trig" else rng.uniform(0.3, 3.0, m)
        ss = SegmentSet(rng.normal(size=(m, 3, 2)), code, shapes)
    segs = np.repeat(np.arange(m), 8)
    lo = np.tile(np.linspace(0.0, 0.875, 8), m)
    hi = lo + 0.125
    guess = 0.5 * (lo + hi)
    t = diagnostics._refine(ss, segs, lo, hi, guess)
    assert np.array_equal(t, diagnostics._refine_numpy(ss, segs, lo, hi, guess))
    bracketed = (ss.kappa_slope(segs, lo) > 0) & (ss.kappa_slope(segs, hi) < 0)
    assert bracketed.sum() >= 5
    for s, a, b, ts in zip(segs[bracketed], lo[bracketed], hi[bracketed], t[bracketed], strict=True):
        scan = np.abs(ss.curvature(np.full(201, s), np.linspace(a, b, 201)))
        at = abs(float(ss.curvature(np.array([s]), np.array([ts]))[0]))
        assert a <= ts <= b and at >= scan.max() * (1 - 1e-9)


def test_a_solve_stopped_while_parameters_approach_their_bounds_says_so() -> None:
    """500 points of a smooth closed curve: at 5,000 steps ~250 t are still walking to a segment
    end (boundary solutions); the note counts them on the returned state and says what to do."""
    from solver.fitting import NEAR_BOUND

    u = np.linspace(0.0, 2.0 * np.pi, 500, endpoint=False)
    r = 100.0 + 20.0 * np.sin(3.0 * u) + 5.0 * np.sin(7.0 * u)
    pts = np.column_stack([r * np.cos(u), r * np.sin(u)])
    stopped = solver.fit(pts, closed=True)
    assert stopped.diagnostics.status == "max-iterations"
    (note,) = [n for n in stopped.diagnostics.notes if n.startswith("stopped at max_iterations")]
    assert stopped.state is not None
    t = np.asarray(stopped.state.parameters)
    gap = np.minimum(t, 1.0 - t)
    near = int(np.count_nonzero((gap > 0.0) & (gap < NEAR_BOUND)))
    assert near > 100 and f"with {near} of 500 point parameters" in note
    assert "a higher max_iterations may let it finish" in note
    # given the steps, they arrive: converged, and no such note
    done = solver.fit(pts, closed=True, max_iterations=12_000)
    assert done.diagnostics.status == "converged"
    assert not any(n.startswith("stopped at max_iterations") for n in done.diagnostics.notes)
    assert len(done.diagnostics.boundary_points) > 100
