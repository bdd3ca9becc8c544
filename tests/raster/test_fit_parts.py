"""Parts of the raster fit measured against known geometry: straight stretches, exact projection."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import solver
from solver.raster import fit, polyline


def test_straight_runs_find_the_straight_parts_of_a_stadium_and_not_its_arcs():
    spacing = 0.5
    top = np.column_stack([np.arange(0.0, 40.0, spacing), np.zeros(80)])
    ang = np.arange(-np.pi / 2, np.pi / 2, spacing / 10.0)
    cap = np.column_stack([40.0 + 10.0 * np.cos(ang), 10.0 + 10.0 * np.sin(ang)])
    bottom = np.column_stack([np.arange(40.0, 0.0, -spacing), np.full(80, 20.0)])
    pts = np.vstack([top, cap, bottom])
    runs = polyline.straight_runs(pts, 0.15, int(24 / spacing))
    assert len(runs) == 2
    for (lo, hi, centre, direction), (a, b) in zip(
        runs, [(0, 79), (len(pts) - 80, len(pts) - 1)], strict=True
    ):
        # each run covers its side, give or take the few samples where the arc is still within 0.15 px
        assert abs(lo - a) <= 4 and abs(hi - b) <= 4, (lo, hi, a, b)
        assert abs(direction[1]) < 1e-9 and abs(abs(direction[0]) - 1.0) < 1e-9
        assert abs(centre[1] - pts[a, 1]) < 1e-9


@pytest.mark.parametrize("bow", [0.3, 0.6, 1.0])
def test_a_straight_side_between_rounded_ends_gets_no_point(bow):
    """A piece between two traced corners: a straight 64 px side, its ends bent ``bow`` px off
    its line over their last 1.5 px (the trace's rounding of a corner; the corners themselves
    where the sides meet, on the line). Its chord runs off the side, so the stretches' splitting
    cuts it at the side sample farthest from the chord (here its middle); since session 45 two
    stretches side by side that together are a polygon's side count as that side
    (``fit.JOIN_SIDES``): no point inside it. An 11 px bar's side at 63° had been two stretches
    meeting in its middle, each given an inset point there."""
    spacing = 0.5
    x = np.arange(0.0, 64.0 + spacing / 2, spacing)
    y = np.zeros_like(x)
    end = x <= 1.5
    y[end] = bow * (1.0 - x[end] / 1.5) ** 2
    y[x >= 62.5] = bow * ((x[x >= 62.5] - 62.5) / 1.5) ** 2
    y[len(x) // 2] = -0.04  # the trace's few hundredths of a pixel of noise, largest mid-side
    pts = np.column_stack([x, y])
    runs = polyline.straight_runs(pts, fit.STRAIGHT_EPS, int(fit.STRAIGHT_MIN_PX / spacing))
    assert len(runs) == 2  # the splitting's cut mid-side (what the joining is for)
    where = pts.copy()
    where[[0, -1], 1] = 0.0  # the corners where their sides meet (``fit.corner_positions``)
    before = where.copy()
    idx, straight = fit._straighten(pts, where, [0, len(pts) - 1], spacing, corners=True)
    assert idx == [0, len(pts) - 1]  # a polygon's side: no point on it
    assert not straight.any() and np.array_equal(where, before)


def test_local_projection_gives_the_exact_distance_to_a_kappa_curve():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = np.column_stack([60 * np.cos(t), 40 * np.sin(t)])
    curve = solver.fit(ring, closed=True, measure=False)
    m = len(curve.controls)
    # probe points: on segment s at parameter u, pushed off along the normal by a known amount
    seg = rng.integers(0, m, 400)
    u = rng.uniform(0.05, 0.95, 400)
    on = curve.evaluate(seg + u)
    tangent = np.gradient(curve.evaluate(np.clip(seg + u + np.array([[-1e-6], [1e-6]]), 0, m)), axis=0)[0]
    tangent /= np.hypot(*tangent.T)[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    push = rng.uniform(-0.8, 0.8, 400)
    probe = on + push[:, None] * normal
    # the probes in the order of the trace: sort by segment, and give each the index of its point
    order = np.lexsort((u, seg))
    probe, push, normal, seg = probe[order], push[order], normal[order], seg[order]
    idx = [int(np.searchsorted(seg, k)) for k in range(m)]
    d, off = fit.nearest(curve, probe, normal, idx)
    assert np.allclose(d, np.abs(push), atol=1e-7), np.abs(d - np.abs(push)).max()
    assert np.allclose(off, push, atol=1e-7)


def test_projection_onto_a_segment_whose_speed_varies_finds_its_nearest_point():
    """A long segment after a short one (the κ-curve of a straight side with close points):
    its speed falls ~20× along it, and a full Newton step from the best of the 9 start
    parameters overshot the minimum. Measured against dense sampling of the segment."""
    ctrl = np.array([[[157.206, 56.84], [152.315, 56.574], [61.552, 56.81]]])
    t = np.linspace(0.0, 1.0, 2_000_001)[:, None]
    dense = (1 - t) ** 2 * ctrl[0, 0] + 2 * t * (1 - t) * ctrl[0, 1] + t**2 * ctrl[0, 2]
    rng = np.random.default_rng(5)
    probe = np.vstack([[156.71, 56.84], [156.21, 56.84],
                       dense[rng.integers(0, len(dense), 300)] + rng.normal(0.0, 0.6, (300, 2))])  # fmt: skip
    lo = hi = np.zeros(len(probe), dtype=np.int64)
    dist, _, _, par = fit._project_local(ctrl, False, lo, hi, probe, np.zeros_like(probe))
    from scipy.spatial import cKDTree

    exact, _ = cKDTree(dense).query(probe)
    # dense samples are at most ~5e-5 px apart: their distance is the exact one to ~1e-9
    assert np.abs(dist - exact).max() < 1e-7, np.abs(dist - exact).max()
    assert dist[0] < 0.03 and 0.0 < par[0] < 0.1  # it was 0.5 px, at the segment's start


def _wobbly_trace(spacing: float = 0.5) -> np.ndarray:
    """Samples every ``spacing`` px (to within 1%) of a closed wobbly curve, ~60 px across."""
    u = np.linspace(0.0, 2 * np.pi, 20000, endpoint=False)
    r = 30.0 + 4.0 * np.sin(3 * u) + 2.0 * np.cos(5 * u)
    dense = np.column_stack([r * np.cos(u), r * np.sin(u)])
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(np.vstack([dense, dense[:1]]), axis=0).T))])
    at = np.arange(0.0, arc[-1] - spacing / 2, spacing)
    return np.column_stack([np.interp(at, arc, np.append(dense[:, k], dense[0, k])) for k in (0, 1)])


def test_local_projection_of_a_two_point_piece_is_the_distance_to_its_line():
    a, b = np.array([3.0, 4.0]), np.array([23.0, 19.0])
    line = solver.fit(np.array([a, b]), measure=False)
    u = np.linspace(-0.2, 1.2, 57)
    side = np.array([-(b - a)[1], (b - a)[0]]) / np.hypot(*(b - a))
    push = np.sin(7 * u)
    probe = a + u[:, None] * (b - a) + push[:, None] * side
    normals = np.tile(side, (len(u), 1))
    d, off = fit.nearest(line, probe, normals, [0, len(u) - 1])
    # beyond the ends: the distance to the end point; along the line: the push
    ends = np.where(u < 0, np.hypot(*(probe - a).T), np.hypot(*(probe - b).T))
    expected = np.where((u >= 0) & (u <= 1), np.abs(push), ends)
    assert np.allclose(d, expected, atol=1e-9)
    inside = (u >= 0) & (u <= 1)
    assert np.allclose(off[inside], push[inside], atol=1e-9)


def _sixteen_points():
    """The wobbly trace, 16 evenly spaced points on it, their κ-curve and its distances."""
    pts = _wobbly_trace()
    normals = fit.trace_normals(pts, True)
    idx = [int(i) for i in np.linspace(0, len(pts), 16, endpoint=False)]
    curve = solver.fit(pts[idx], closed=True, measure=False)
    return pts, normals, idx, curve, fit.nearest(curve, pts, normals, idx)


@pytest.mark.parametrize(
    ("jacobian", "dense", "method"),
    [("implicit", 1000, "lm"), ("implicit", 0, "lm"), ("implicit", 0, "trf"), ("2-point", 1000, "trf")],
)
def test_polish_moves_the_points_to_a_closer_curve_through_them(jacobian, dense, method, monkeypatch):
    monkeypatch.setattr(fit, "POLISH_DENSE", dense)  # 0: the sparse exact Jacobian (trf: by LSMR)
    pts, normals, idx, curve, before = _sixteen_points()
    where = pts.copy()
    check = np.ones(len(pts))
    polished, moved, after = fit._polish(
        pts, normals, where, idx, True, curve, np.inf, check, before, 20, jacobian, method
    )
    # least squares on the samples' normal offsets: markedly lower, and the worst sample too
    assert np.sum(after[1] ** 2) < 0.5 * np.sum(before[1] ** 2), (
        np.sum(after[1] ** 2),
        np.sum(before[1] ** 2),
    )
    assert after[0].max() < before[0].max()
    # the reported distances are those of the returned curve, which passes through the moved points
    again = fit.nearest(polished, pts, normals, idx)
    assert np.allclose(again[0], after[0], atol=1e-9)
    polished = fit._settle(polished, moved[idx], True)  # the loop's fast-path curve as a Curve
    at = polished.evaluate(np.arange(len(idx)) + np.asarray(polished.state.parameters))
    assert np.abs(at - moved[idx]).max() < 1e-6
    # each point moved at most POLISH_MOVE px along the trace's normal and along its tangent
    shift = moved[idx] - pts[idx]
    along_normal = np.abs(np.sum(shift * normals[idx], axis=1))
    assert along_normal.max() <= fit.POLISH_MOVE + 1e-9
    assert np.hypot(*shift.T).max() <= np.sqrt(2) * fit.POLISH_MOVE + 1e-9
    # samples away from the points were left as they were
    assert np.array_equal(np.delete(moved, idx, axis=0), np.delete(pts, idx, axis=0))


def test_polish_steps_go_as_far_down_as_scipys_trust_region():
    """The compiled steps (``lm``) end where scipy's ``least_squares`` does, within 2%, on the same budget."""
    pts, normals, idx, curve, before = _sixteen_points()
    costs = {}
    for method in ("lm", "trf"):
        _, _, after = fit._polish(pts, normals, pts.copy(), idx, True, curve, np.inf, np.ones(len(pts)),
                                  before, fit.POLISH_EVALS, "implicit", method)  # fmt: skip
        costs[method] = float(np.sum(after[1] ** 2))
    assert costs["lm"] <= 1.02 * costs["trf"], costs
    assert costs["lm"] < 0.6 * float(np.sum(before[1] ** 2)), costs


def _box_problem(m: np.ndarray, b: np.ndarray):
    def fun(x):
        return m @ x - b

    def normal(x, r):
        return m.T @ m, m.T @ r

    return fun, normal


def test_box_lm_solves_a_bounded_linear_least_squares_problem_as_lsq_linear_does():
    from scipy.optimize import lsq_linear

    rng = np.random.default_rng(3)
    m = rng.normal(size=(60, 8))
    b = m @ rng.uniform(-1.0, 1.0, 8) + 0.1 * rng.normal(size=60)
    expected = lsq_linear(m, b, bounds=(-0.4, 0.4), tol=1e-12).x
    assert np.sum(np.abs(expected) > 0.4 - 1e-9) >= 2  # some bounds are active at the answer
    x = fit._box_lm(*_box_problem(m, b), 8, 0.4, 200, 1e-12, 1e-15)
    assert np.abs(x).max() <= 0.4
    assert np.allclose(x, expected, atol=1e-6), (x, expected)


def test_box_lm_follows_a_curved_valley_to_the_boxed_minimum():
    # Rosenbrock's residuals: the minimum (1, 1) is outside the box; within |x| ≤ 0.5 it is at (0.5, 0.25)
    def fun(x):
        return np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])

    def normal(x, r):
        jm = np.array([[-20.0 * x[0], 10.0], [-1.0, 0.0]])
        return jm.T @ jm, jm.T @ r

    x = fit._box_lm(fun, normal, 2, 0.5, 100, 1e-12, 1e-15)
    assert np.allclose(x, [0.5, 0.25], atol=1e-6), x


def _cyclic_band(rng: np.random.Generator, q: int, width: int) -> np.ndarray:
    """A tall Jacobian whose rows each touch ``width`` cyclically consecutive columns (a closed piece's)."""
    jm = np.zeros((3 * q, q))
    for r in range(3 * q):
        cols = (r // 3 + np.arange(width)) % q
        jm[r, cols] = rng.normal(size=width)
    return jm


@pytest.mark.parametrize("radius", [1e-3, 0.05, 0.3, 100.0])
@pytest.mark.parametrize("shape", ["dense", "cyclic band"])
def test_trust_region_step_is_the_constrained_minimiser_of_the_model(radius, shape):
    rng = np.random.default_rng(11)
    jm = rng.normal(size=(30, 10)) if shape == "dense" else _cyclic_band(rng, 10, 3)
    a, g = jm.T @ jm, jm.T @ rng.normal(size=len(jm))
    if shape != "dense":  # the envelope skips zeros: a band, and full rows where it wraps
        assert a[5, 0] == 0.0 and a[9, 0] != 0.0
    gauss_newton = -np.linalg.solve(a, g)
    for carried in (0.0, 5.0):
        step, mu = fit._tr_step(a, g, radius, carried)
        size = float(np.linalg.norm(step))
        assert size <= 1.1 * radius
        # the optimality conditions: (A + μI) p = −g, μ ≥ 0, and μ > 0 only on the boundary
        assert mu >= 0.0
        assert np.allclose((a + mu * np.eye(10)) @ step, -g, atol=1e-8 * np.abs(g).max())
        if size < 0.9 * radius:
            assert mu == 0.0 and np.allclose(step, gauss_newton)
    # no step within the radius lowers the model more (against random ones on the sphere's inside)
    model = lambda p: g @ p + 0.5 * p @ a @ p  # noqa: E731
    trial = rng.normal(size=(2000, 10))
    trial *= (radius * rng.uniform(0, 1, 2000) ** 0.1 / np.linalg.norm(trial, axis=1))[:, None]
    best = min(model(p) for p in trial)
    assert model(fit._tr_step(a, g, radius, 0.0)[0]) <= best + 1e-12


def test_normal_equations_from_entries_are_those_of_the_dense_jacobian():
    rng = np.random.default_rng(5)
    rows, q = 40, 9
    jm = np.zeros((rows, q))
    r_list, c_list = [], []
    for j in range(rows):
        cols = rng.choice(q, size=int(rng.integers(0, 5)), replace=False)
        r_list += [j] * len(cols)
        c_list += list(cols)
    r_idx, c_idx = np.asarray(r_list, np.int64), np.asarray(c_list, np.int64)
    v = rng.normal(size=len(r_idx))
    jm[r_idx, c_idx] = v
    res = rng.normal(size=rows)
    a, g = fit._normal_equations(r_idx, c_idx, v, res, q)
    assert np.allclose(a, jm.T @ jm, atol=1e-12) and np.allclose(g, jm.T @ res, atol=1e-12)


def test_polish_keeps_the_curve_when_the_tolerance_would_be_broken():
    pts, normals, idx, curve, before = _sixteen_points()
    tight = 0.5 * float(before[0].max())  # not even the start meets it
    kept, where, after = fit._polish(
        pts, normals, pts.copy(), idx, True, curve, tight, np.ones(len(pts)), before, 20
    )
    assert kept is curve and np.array_equal(where, pts) and after is before


def test_polish_jacobian_is_the_derivative_of_the_offsets():
    """The exact Jacobian of the polish matches central differences of refit offsets."""
    from solver.fitting import kappa_sensitivity, refit_kappa

    trace = _wobbly_trace()
    for closed in (True, False):
        pts = trace if closed else trace[: len(trace) // 2]
        normals = fit.trace_normals(pts, closed)
        idx = [int(i) for i in np.linspace(0, len(pts) - (0 if closed else 1), 12 if closed else 7,
                                           endpoint=not closed)]  # fmt: skip
        at = pts[idx]
        curve = solver.fit(at, closed=closed, measure=False)
        lo, hi = fit._windows(idx, len(pts), closed)
        _, _, seg, par = fit._project_local(curve.controls, closed, lo, hi, pts, normals)
        # samples next to joins, where τ* crosses over into the next segment
        assert np.any(np.minimum(par, 1.0 - par) < 0.01)
        inner = np.arange(len(idx)) if closed else np.arange(1, len(idx) - 1)
        which = np.repeat(inner, 2)
        dirs = np.empty((len(which), 2))
        dirs[0::2], dirs[1::2] = normals[np.asarray(idx)[inner]], np.eye(2)[np.arange(len(inner)) % 2]
        dc, dl, _ = kappa_sensitivity(at, closed, curve.state, which, dirs)
        near = which - (0 if closed else 1)
        r, col, v = fit._offset_jacobian(curve.controls, closed, seg, par, pts, normals, curve.state.controls,
                                         np.asarray(curve.state.ratios), dc, dl, near, len(which))  # fmt: skip
        jac = np.zeros((len(pts), len(which)))
        jac[r, col] = v
        h = 1e-4
        for j, (k, v) in enumerate(zip(which, dirs, strict=True)):
            offs = []
            for sign in (1.0, -1.0):
                p = at.copy()
                p[k] += sign * h * v
                ctrl, _, _ = refit_kappa(p, closed, curve.state)
                offs.append(fit._project_local(ctrl, closed, lo, hi, pts, normals)[1])
            fd = (offs[0] - offs[1]) / (2 * h)
            assert np.abs(fd - jac[:, j]).max() <= 1e-6 + 1e-5 * np.abs(fd).max(), (closed, j)


def test_predicted_state_is_first_order_in_the_moves():
    """``fit._predicted`` from the solution's derivatives: its distance from the moved points'
    solution falls with the square of the move (h → h/2: about a quarter), and at every size it
    is nearer that solution than the unmoved one is."""
    from solver.fitting import kappa_sensitivity, refit_kappa

    pts, normals, idx, curve, _ = _sixteen_points()
    at = pts[idx]
    state = curve.state
    which = np.repeat(np.arange(len(idx)), 2)
    dirs = np.empty((len(which), 2))
    dirs[0::2], dirs[1::2] = normals[idx], normals[idx] @ np.array([[0.0, -1.0], [1.0, 0.0]])
    dc, dl, dt = kappa_sensitivity(at, True, state, which, dirs)
    dx = np.random.default_rng(43).normal(size=len(which))
    misses = []
    for h in (0.2, 0.1, 0.05):
        moved = at.copy()
        np.add.at(moved, which, h * dx[:, None] * dirs)
        _, exact, _ = refit_kappa(moved, True, state)
        cp, lp, tp = fit._predicted(np.asarray(state.controls), np.asarray(state.ratios),
                                    np.asarray(state.parameters), dc, dl, dt, h * dx)  # fmt: skip
        miss = np.abs(cp - exact.controls).max()
        assert miss < 0.5 * np.abs(np.asarray(state.controls) - exact.controls).max(), h
        assert np.abs(lp - exact.ratios).max() < np.abs(np.asarray(state.ratios) - exact.ratios).max(), h
        misses.append(miss)
    assert misses[1] < 0.35 * misses[0] and misses[2] < 0.35 * misses[1], misses


def test_polish_from_predicted_starts_finds_the_same_points_in_fewer_steps(monkeypatch):
    """The polish's trial refits start at the prediction (``POLISH_PREDICT``): on the wobbly
    trace's 16 points at 20 evaluations it ends at the points it ends at from the latest
    evaluation's solution, with fewer solver steps (the Python polish, which reads the flag at
    run time)."""
    monkeypatch.setattr(fit, "COMPILED_SIMPLIFY", False)
    pts, normals, idx, curve, before = _sixteen_points()
    check = np.ones(len(pts))
    got = {}
    for predict in (False, True):
        monkeypatch.setattr(fit, "POLISH_PREDICT", predict)
        tally = [0]
        token = fit._STEPS.set(tally)
        try:
            _, moved, after = fit._polish(pts, normals, pts.copy(), idx, True, curve, np.inf, check, before, 20)
        finally:
            fit._STEPS.reset(token)
        got[predict] = (moved[idx], np.sum(after[1] ** 2), tally[0])
    assert np.abs(got[True][0] - got[False][0]).max() < 1e-6
    assert got[True][1] == pytest.approx(got[False][1], rel=1e-9)
    assert got[True][2] < got[False][2], (got[True][2], got[False][2])


def test_window_mean_sums_as_numpy_does_bit_for_bit():
    # the compiled nudge takes each window's mean with numpy's own summation order (pairwise,
    # blocks of 8, split above 128), so that the nudged positions are numpy's to the last bit
    rng = np.random.default_rng(11)
    for n in [*range(1, 40), 127, 128, 129, 255, 256, 257, 1000, 4099]:
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-4, 4, size=n)
        padded = np.concatenate([rng.normal(size=3), a])
        assert fit._pairwise_sum(padded, 3, n) / n == a.mean(), n


def test_spans_match_the_search_of_every_sample_among_the_input_samples():
    rng = np.random.default_rng(5)
    for _ in range(200):
        n = int(rng.integers(5, 300))
        closed = bool(rng.integers(0, 2))
        count = int(rng.integers(3 if closed else 2, min(n, 30)))
        idx = sorted(rng.choice(n, count, replace=False).tolist())
        if not closed:
            idx = sorted({0, n - 1, *idx})
        lo, hi = fit._windows(idx, n, closed)
        k = np.searchsorted(np.asarray(idx), np.arange(n), side="right") - 1
        m = len(idx) if closed else max(len(idx) - 2, 1)
        if closed:
            k = np.where(k < 0, len(idx) - 1, k)
            want_lo, want_hi = k - 1, k + 2
        else:
            k = np.clip(k, 0, len(idx) - 2)
            want_lo, want_hi = np.maximum(k - 2, 0), np.minimum(k + 1, m - 1)
        assert np.array_equal(lo, want_lo) and np.array_equal(hi, want_hi)


def test_local_projection_skips_only_segments_that_cannot_be_nearer():
    # the box test must not change the answer: the same as projecting onto every segment of
    # each sample's window, one window at a time
    rng = np.random.default_rng(8)
    t = np.linspace(0, 2 * np.pi, 9, endpoint=False)
    ring = np.column_stack([50 * np.cos(t) + rng.normal(0, 4, 9), 30 * np.sin(t) + rng.normal(0, 4, 9)])
    curve = solver.fit(ring, closed=True, measure=False)
    m = len(curve.controls)
    pts = curve.evaluate(np.sort(rng.uniform(0, m, 600))) + rng.normal(0, 1.5, (600, 2))
    normals = rng.normal(size=(600, 2))
    lo = rng.integers(-3, m, 600)
    hi = lo + rng.integers(0, 5, 600)
    dist, off, seg, par = fit._project_local(curve.controls, True, lo, hi, pts, normals)
    for j in range(len(pts)):
        best = None
        for s0 in range(lo[j], hi[j] + 1):  # one segment at a time: nothing to skip
            one = fit._project_local(curve.controls, True, np.array([s0]), np.array([s0]), pts[j : j + 1],
                                     normals[j : j + 1])  # fmt: skip
            if best is None or one[0][0] < best[0][0]:
                best = one
        assert best is not None
        assert (dist[j], off[j], seg[j], par[j]) == (best[0][0], best[1][0], best[2][0], best[3][0])


def test_nudges_of_other_families_give_up_within_their_budget(monkeypatch):
    """A ring traced at a tight tolerance with the εκ trigonometric basis: some nudges move the
    points where that basis has no solution. Each such refit stops within
    NUDGE_MAX_ITERATIONS warm and as many cold (before: warm budget, a 5,000-step cold solve
    and the least-squares fallback, 6,100 iterations and ~4 s each), and the fit goes on."""
    import cv2

    from solver.raster.pipeline import VectorizeOptions, vectorize

    gray = np.full((73, 92), 255, np.uint8)
    cv2.circle(gray, (46, 36), 24, 0, 3)
    real = solver.fit
    warm: list[tuple[bool, int]] = []

    def recorded(*args, **kwargs):
        curve = real(*args, **kwargs)
        if kwargs.get("state") is not None:
            warm.append((curve.diagnostics.converged, curve.diagnostics.iterations))
        return curve

    from solver import fitting

    real_fast = fitting.refit_family

    def recorded_fast(points, closed, family, params, state, max_iterations=None, fallbacks=True):
        got = real_fast(points, closed, family, params, state, max_iterations, fallbacks)
        if state is not None and isinstance(got, solver.Curve):  # the fast path's unconverged ones
            warm.append((got.diagnostics.converged, got.diagnostics.iterations))
        elif state is not None and got is not None:
            warm.append((True, got.steps))
        return got

    monkeypatch.setattr(fit.solver, "fit", recorded)
    monkeypatch.setattr(fitting, "refit_family", recorded_fast)  # the loop's fast path
    # nudges as far as before NUDGE_REACH (session 17), which keeps this ring's points close
    # enough to their samples that no nudge is hopeless any more
    monkeypatch.setattr(fit, "NUDGE_REACH", 100.0)
    res = vectorize(gray, VectorizeOptions(mode="outline", family="epsilon-trig", tolerance=0.342))
    failed = [it for ok, it in warm if not ok]
    assert failed, "the input no longer exercises a hopeless nudge"
    assert max(failed) <= 2 * fit.NUDGE_MAX_ITERATIONS
    assert len(res["paths"]) == 2 and not res["failed"]


def test_a_nudge_keeps_each_point_within_reach_of_its_traced_sample():
    """However far the trace's offsets push, a nudged point stays within ``reach`` of its sample."""
    n = 40
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    pts = np.column_stack([np.cos(t), np.sin(t)]) * 20.0
    normals = pts / 20.0
    centre = np.arange(0, n, 5, dtype=np.int64)
    start = (centre - 2) % n
    length = np.full(len(centre), 5, dtype=np.int64)
    pos = pts.copy()
    off = np.full(n, 3.0)  # every window asks for 0.8 x 3 px, capped at 0.5 per round
    for _ in range(6):
        pos = fit._nudged(pos, off, normals, centre, start, length, True, 0.8, 0.5, pts, 0.95)
    moved = np.hypot(*(pos - pts).T)
    assert np.all(moved[centre] <= 0.95 + 1e-12) and moved[centre].max() > 0.9
    assert np.all(moved[np.setdiff1d(np.arange(n), centre)] == 0.0)


def test_rounds_that_run_out_report_the_curve_they_return():
    """With the rounds spent right after an insertion, the inserted points are fitted and
    that curve is the one measured: the reported distances are the returned curve's."""
    from scipy.spatial import cKDTree

    from solver.raster.salient import CURVATURE_MAX, Salient

    n = 400
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    pts = np.column_stack([np.cos(t), 0.45 * np.sin(t)]) * 60.0 + 100.0
    spacing = float(polyline.perimeter(pts, True)) / n
    sal = Salient(index=np.array([0, 100, 200, 300]), kind=[CURVATURE_MAX] * 4, score=np.ones(4))
    for rounds in (1, 2):
        fp = fit.fit_polyline(pts, True, sal, spacing=spacing, tolerance=0.02, max_rounds=rounds)
        dense = np.vstack([c.evaluate(np.linspace(0.0, len(c.controls), 1000 * len(c.controls))) for c in fp.curves])
        d = cKDTree(dense).query(pts)[0]  # the returned curve's distances, by dense samples
        assert len(fp.index) > 4 * rounds  # points were inserted in the last round
        assert abs(fp.max_error - float(d.max())) <= 0.003
        assert fp.within_tolerance == (fp.max_error <= 0.02)


def test_a_kappa_piece_within_tolerance_at_its_first_fit_goes_straight_to_its_final_step(monkeypatch):
    """EARLY_FINAL: no round nudge (unbounded, it could push a span out) once the curve fits.

    The final step is the final polish (FINAL_POLISH_EVALS), or with it off the final nudges.
    The Python loop's nudges and polish are recorded (the compiled loop, which gives the same
    curve as checked at the end, makes its nudges inside one compiled call)."""
    from solver.raster.salient import CURVATURE_MAX, Salient

    monkeypatch.setattr(fit, "COMPILED_KAPPA", False)

    n = 400
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    pts = np.column_stack([np.cos(t), 0.45 * np.sin(t)]) * 60.0 + 100.0
    spacing = float(polyline.perimeter(pts, True)) / n
    sal = Salient(index=np.array([0, 100, 200, 300]), kind=[CURVATURE_MAX] * 4, score=np.ones(4))
    calls: list[int | str] = []
    real_nudge, real_polish = fit._nudge, fit._final_polish

    def nudge(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202 - records its rounds argument
        calls.append(args[8])
        return real_nudge(*args, **kwargs)

    def polish(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202 - records the final polish
        calls.append("polish")
        return real_polish(*args, **kwargs)

    monkeypatch.setattr(fit, "_nudge", nudge)
    monkeypatch.setattr(fit, "_final_polish", polish)
    for evals, final in ((fit.FINAL_POLISH_EVALS, "polish"), (0, fit.NUDGE_FINAL)):
        monkeypatch.setattr(fit, "FINAL_POLISH_EVALS", evals)
        monkeypatch.setattr(fit, "EARLY_FINAL", True)
        calls.clear()
        fp = fit.fit_polyline(pts, True, sal, spacing=spacing, tolerance=1.0)
        assert fp.rounds == 1 and fp.within_tolerance  # one fit, no insertion
        assert calls == [final]  # the final step only
        calls.clear()
        monkeypatch.setattr(fit, "EARLY_FINAL", False)
        fit.fit_polyline(pts, True, sal, spacing=spacing, tolerance=1.0)
        assert calls == [1, final]  # the round's nudge, then the final step
    monkeypatch.setattr(fit, "_nudge", real_nudge)
    monkeypatch.setattr(fit, "_final_polish", real_polish)
    for evals in (2, 0):
        monkeypatch.setattr(fit, "FINAL_POLISH_EVALS", evals)
        for early in (True, False):
            monkeypatch.setattr(fit, "EARLY_FINAL", early)
            monkeypatch.setattr(fit, "COMPILED_KAPPA", False)
            python = fit.fit_polyline(pts, True, sal, spacing=spacing, tolerance=1.0)
            monkeypatch.setattr(fit, "COMPILED_KAPPA", True)
            compiled = fit.fit_polyline(pts, True, sal, spacing=spacing, tolerance=1.0)
            assert python.position.tolist() == compiled.position.tolist()
            assert python.curves[0].controls.tolist() == compiled.curves[0].controls.tolist()
            assert (python.rounds, python.iterations) == (compiled.rounds, compiled.iterations)


def test_cached_gaussian_kernels_filter_as_scipy_does_bit_for_bit():
    """The trace's smoothing and derivatives reuse scipy's kernels (``polyline._kernel``):
    the numbers must be those of ``gaussian_filter1d`` exactly, at every order and mode."""
    from scipy.ndimage import gaussian_filter1d

    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(1, 200))
        pts = rng.normal(size=(n, 2)) * rng.uniform(1.0, 500.0)
        sigma = float(rng.uniform(0.3, 30.0))
        order = int(rng.integers(0, 3))
        mode = str(rng.choice(["wrap", "nearest"]))
        want = gaussian_filter1d(pts, sigma, axis=0, order=order, mode=mode)
        assert np.array_equal(polyline._gaussian(pts, sigma, order, mode), want)


def test_epsilon_at_two_thirds_is_returned_as_the_kappa_curve_it_equals():
    """``_elevated``: the εκ solve (a = 2/3) from a κ solution is the same curve, as cubics;
    the distances handed in grow by the measured gap only."""
    t = np.linspace(0.0, 2.0 * np.pi, 9, endpoint=False)
    ring = np.column_stack([50.0 * np.cos(t) + 7.0 * np.cos(3 * t), 30.0 * np.sin(t)]) + 100.0
    for closed, pts in ((True, ring), (False, ring[:6])):
        kappa = solver.fit(pts, closed=closed, measure=False)
        dist = np.full(4, 0.25)
        notes: list[str] = []
        got = fit._elevated(kappa, dist, notes)
        assert got.family == "epsilon" and not notes
        assert all(s["type"] == "cubic" and abs(s["a"] - 2.0 / 3.0) < 1e-15 for s in got.segments)
        u = np.linspace(0.0, len(kappa.controls), 2001)
        assert np.abs(got.evaluate(u) - kappa.evaluate(u)).max() < 1e-9
        assert np.all(dist >= 0.25) and np.all(dist - 0.25 < 1e-9)
        assert got.diagnostics.converged


def test_prune_trials_of_other_families_give_up_within_the_nudge_budget(monkeypatch):
    """``simplify`` with the εκ trigonometric basis: a refit without one point is a trial like
    a nudge, started warm from the converged curve; one that does not converge is dropped, so
    it gets the nudges' budget and no fallback solves. Before, each failed trial of a fuzz
    sketch (118 × 77 noise at 0.1 px) ran 1,000 steps and the least-squares fallbacks: 48
    trials on a 48-point piece took 4.5 s."""
    import sys

    import cv2

    from solver.raster.pipeline import VectorizeOptions, vectorize

    real = solver.fit
    trials: list[tuple[bool, int, dict]] = []

    def recorded(*args, **kwargs):
        curve = real(*args, **kwargs)
        if sys._getframe(2).f_code.co_name == "_prune_trial":
            trials.append((curve.diagnostics.converged, curve.diagnostics.iterations, kwargs))
        return curve

    from solver import fitting

    real_fast = fitting.refit_family

    def recorded_fast(points, closed, family, params, state, max_iterations=None, fallbacks=True):
        got = real_fast(points, closed, family, params, state, max_iterations, fallbacks)
        if sys._getframe(2).f_code.co_name == "_prune_trial" and got is not None:
            done = (got.diagnostics.converged, got.diagnostics.iterations) if isinstance(got, solver.Curve) else (
                True, got.steps)
            trials.append((*done, {"fallbacks": fallbacks, "max_iterations": max_iterations}))
        return got

    monkeypatch.setattr(fit.solver, "fit", recorded)
    monkeypatch.setattr(fitting, "refit_family", recorded_fast)  # the loop's fast path
    # blobs of blurred noise (seed 0 alone until session 45, whose detector change left it no failing trial)
    for seed in (0, 1, 2):
        rng = np.random.default_rng(seed)
        gray = (cv2.GaussianBlur(rng.uniform(0, 255, (40, 40)), (0, 0), 2.5) > 127).astype(np.uint8) * 255
        res = vectorize(gray, VectorizeOptions(mode="outline", family="epsilon-trig", tolerance=0.15, simplify=True))
        assert res["paths"] and not res["failed"]
    assert all(kw["fallbacks"] is False and kw["max_iterations"] <= fit.NUDGE_MAX_ITERATIONS for _, _, kw in trials)
    failed = [it for ok, it, _ in trials if not ok]
    assert failed, "the inputs no longer exercise a failing prune trial"
    assert max(failed) <= 2 * fit.NUDGE_MAX_ITERATIONS


def test_windowed_distances_of_other_families_are_the_nearest_of_each_samples_own_segments():
    """A trigonometric curve's distances (one segment per point): per traced sample, the nearest of
    the dense curve samples on the segments around its span (``_windows``), as a plain scan of
    them finds it (the segment boxes only skip work)."""
    t = np.linspace(0.0, 2.0 * np.pi, 9, endpoint=False)
    at = np.column_stack([40.0 * np.cos(t), 12.0 * np.sin(t)])
    curve = solver.fit(at, closed=True, family="epsilon-trig", a=0.8)
    s = np.linspace(0.0, 2.0 * np.pi, 600, endpoint=False)
    rng = np.random.default_rng(3)
    pts = np.column_stack([40.6 * np.cos(s), 12.4 * np.sin(s)]) + rng.normal(0.0, 0.2, (600, 2))
    normals = fit.trace_normals(pts, True)
    idx = sorted(int(np.argmin(np.hypot(*(pts - p).T))) for p in at)
    dist, off = fit.nearest(curve, pts, normals, idx)
    samples = fit.sample_curve(curve)
    m = len(curve.controls)
    per = (len(samples) - 1) // m
    lo, hi = fit._windows(idx, len(pts), True)
    for j in range(len(pts)):
        own = np.vstack([samples[(q % m) * per : (q % m + 1) * per + 1] for q in range(lo[j], hi[j] + 1)])
        gap = np.hypot(*(own - pts[j]).T)
        k = int(np.argmin(gap))
        assert abs(dist[j] - gap[k]) <= 1e-12
        assert abs(off[j] - float(np.dot(pts[j] - own[k], normals[j]))) <= 1e-12
    assert 0.1 < float(np.abs(off).mean()) < 1.0  # the trace lies ~0.5 px outside the curve


def _count_outcomes(monkeypatch) -> list[int]:
    """The outcomes (DONE / BAILED) of every compiled κ loop call from here on, as they come."""
    from solver.raster import kappa_loop

    outcomes: list[int] = []
    refine = kappa_loop.refine

    def counted(*args):
        got = refine(*args)
        outcomes.append(int(got[0]))
        return got

    monkeypatch.setattr(kappa_loop, "refine", counted)
    return outcomes


def _vectorize_both(monkeypatch, gray, opts, switch="COMPILED_KAPPA", counter=None):
    """The vectorize with the Python code and with the compiled one (``fit.<switch>`` off, on),
    and the compiled calls' outcomes (DONE / BAILED) in the second (``counter``: what counts
    them, by default the κ loop's)."""
    from solver.raster.pipeline import vectorize

    outcomes = (counter or _count_outcomes)(monkeypatch)
    monkeypatch.setattr(fit, switch, False)
    python = vectorize(gray, opts)
    assert outcomes == []
    monkeypatch.setattr(fit, switch, True)
    compiled = vectorize(gray, opts)
    return python, compiled, outcomes


def _same_answers(a, b):
    assert a["svg"] == b["svg"]
    assert len(a["paths"]) == len(b["paths"])
    for p, q in zip(a["paths"], b["paths"], strict=True):
        assert p["points"] == q["points"]
        assert p["segments"] == q["segments"]
        assert p["diagnostics"] == q["diagnostics"]  # iterations, rounds, errors, notes: every number


@pytest.mark.parametrize("name", ["sk_horse", "syn_sketch_junctions", "syn_wobbly_loop", "syn_circles",
                                  "syn_star_filled"])  # fmt: skip
@pytest.mark.parametrize("mode", ["outline", "centerline"])
def test_the_compiled_kappa_loop_gives_the_python_loops_answer_bit_for_bit(monkeypatch, shared_dir, name, mode):
    """The κ rounds and nudges in one compiled call (``kappa_loop.refine``) against the Python
    loop they replace: the same points, segments, SVG and diagnostics, number for number, at
    the default tolerance and a tighter one, with and without ``simplify`` (which continues
    from the loop's curve); and the compiled loop did the work (it did not hand it back)."""
    import cv2

    from solver.raster import kappa_loop
    from solver.raster.pipeline import VectorizeOptions

    gray = cv2.imread(str(shared_dir / "raster-samples" / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
    for tolerance, simplify in ((1.0, False), (0.4, False), (1.0, True)):
        python, compiled, outcomes = _vectorize_both(
            monkeypatch, gray, VectorizeOptions(mode=mode, tolerance=tolerance, simplify=simplify)
        )
        _same_answers(python, compiled)
        assert outcomes and outcomes.count(kappa_loop.DONE) == len(outcomes), outcomes


def test_the_compiled_kappa_loop_on_synthetic_sketches_and_where_it_hands_back(monkeypatch):
    """Unseen synthetic sketches (filled and stroked, outline and auto): the compiled loop's
    answers are the Python loop's. A piece whose points lie on a line has a refit the fast
    path leaves to ``solver.fit`` (its closed form): the compiled loop hands it back, and
    the answer is still the Python loop's."""
    import sys
    from pathlib import Path

    from solver.raster import kappa_loop
    from solver.raster.pipeline import VectorizeOptions

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
    import synthetic

    done = 0
    for seed in (500_003, 500_011, 500_042, 500_077):
        sketch = synthetic.make(seed)
        for mode in ("outline", "auto"):
            python, compiled, outcomes = _vectorize_both(monkeypatch, sketch.image, VectorizeOptions(mode=mode))
            _same_answers(python, compiled)
            done += outcomes.count(kappa_loop.DONE)
    assert done > 0
    # a straight piece: three collinear points, the trace along their line
    pts = np.column_stack([np.arange(0.0, 60.0, 0.5), np.zeros(120)])
    pts[:, 1] += 0.3 * np.sin(pts[:, 0] / 3.0)  # within tolerance of the line, but not on it
    outcomes = _count_outcomes(monkeypatch)
    answers = []
    for compiled_loop in (False, True):
        monkeypatch.setattr(fit, "COMPILED_KAPPA", compiled_loop)
        where = pts.copy()
        where[[0, 60, 119], 1] = 0.0  # the input points on the x axis: a straight refit
        sharp = np.abs(polyline.curvature(pts, False, 2.0))
        curve, idx, d, rounds = fit._refine(pts, where, [0, 60, 119], False, "kappa", {}, 1.0, 12, sharp,
                                            np.ones(len(pts)), 2, [])  # fmt: skip
        answers.append((curve.controls.tolist(), idx, d.tolist(), rounds, where.tolist()))
    assert outcomes == [kappa_loop.BAILED]
    assert answers[0] == answers[1]


@pytest.mark.parametrize("name", ["sk_horse", "syn_sketch_junctions", "syn_star_filled", "syn_circles",
                                  "syn_wobbly_loop"])  # fmt: skip
def test_a_paths_pieces_refined_on_threads_give_the_answer_of_one_after_the_other(monkeypatch, shared_dir, name):
    """FIT_THREADS: the compiled κ loops of a path's pieces (between its corners) run at once on
    threads, the next path started while the last one settles, and the answer is the one of
    the pieces and paths fitted one after the other, number for number; the threads did run
    loops (every image has several pieces or several paths). With ``simplify`` each piece's
    removals and polishes run on its thread too, and the answer is again the same. Pieces under
    THREAD_MIN_SAMPLES stay on the caller's thread; with that bound at 0 every piece goes to
    the threads, and the answer is the same again."""
    import cv2

    from solver.raster import kappa_loop, simplify_loop
    from solver.raster.pipeline import VectorizeOptions, vectorize

    gray = cv2.imread(str(shared_dir / "raster-samples" / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
    threads: set[str] = set()
    pruned: set[str] = set()
    pooled = False
    refine, prune = kappa_loop.refine, simplify_loop.prune

    sizes: dict[str, list[int]] = {}  # the samples of each piece a thread's loop refined
    default = fit.THREAD_MIN_SAMPLES

    def seen(*args):
        threads.add(threading.current_thread().name)
        sizes.setdefault(threading.current_thread().name[:10], []).append(len(args[0]))
        return refine(*args)

    def seen_prune(*args):
        pruned.add(threading.current_thread().name)
        return prune(*args)

    monkeypatch.setattr(kappa_loop, "refine", seen)
    monkeypatch.setattr(simplify_loop, "prune", seen_prune)
    for opts in (VectorizeOptions(mode="outline"), VectorizeOptions(mode="outline", tolerance=0.4),
                 VectorizeOptions(mode="centerline"), VectorizeOptions(mode="outline", simplify=True)):  # fmt: skip
        threads.clear()
        pruned.clear()
        monkeypatch.setattr(fit, "FIT_THREADS", 1)
        alone = vectorize(gray, opts)
        assert threads == {threading.current_thread().name}
        assert pruned <= {threading.current_thread().name}
        monkeypatch.setattr(fit, "FIT_THREADS", 2)
        sizes.clear()
        together = vectorize(gray, opts)
        _same_answers(alone, together)
        assert min(sizes.get("kcurve-fit", [fit.THREAD_MIN_SAMPLES])) >= fit.THREAD_MIN_SAMPLES
        pooled = pooled or any(t.startswith("kcurve-fit") for t in threads)
        monkeypatch.setattr(fit, "THREAD_MIN_SAMPLES", 0)
        sizes.clear()
        _same_answers(alone, vectorize(gray, opts))
        assert "kcurve-fit" in sizes
        monkeypatch.setattr(fit, "THREAD_MIN_SAMPLES", default)
        if opts.simplify and name != "syn_star_filled":  # the star's pieces are lines: nothing to try
            # (a piece the compiled loop handed back is refined, and simplified, on the caller's thread)
            assert any(t.startswith("kcurve-fit") for t in pruned), pruned
    assert pooled


def _subpixel_reference(chain, grayf, level, hole):
    """The sub-pixel search as numpy masks over the whole (points × probes) array (its form
    until session 25, with session 41's ink-to-ground direction: a change counts only where
    the gray rises through ``level`` along the normal that points from the ink, by the
    chain's orientation), for :func:`outline.subpixel`'s compiled rows to be held to."""
    from solver.raster import outline

    d1 = polyline.first_derivative(chain, True, 2.0)
    norm = np.hypot(d1[:, 0], d1[:, 1])[:, None]
    normal = np.column_stack([-d1[:, 1], d1[:, 0]]) / np.maximum(norm, 1e-12)
    steps = np.linspace(-outline.SEARCH, outline.SEARCH, int(round(2 * outline.SEARCH / 0.1)) + 1)
    probe = chain[:, None, :] + steps[None, :, None] * normal[:, None, :]
    v = outline.gray_at(grayf, probe) - level
    sign = np.signbit(v)
    # the shoelace area: negative for an outer boundary, positive for a hole, as cv2 runs them
    area = float(np.sum(chain[:, 0] * np.roll(chain[:, 1], -1) - np.roll(chain[:, 0], -1) * chain[:, 1]))
    from_ink = (area < 0.0) != hole or area == 0.0
    change = (sign[:, :-1] & ~sign[:, 1:]) if from_ink else (~sign[:, :-1] & sign[:, 1:])
    mid = 0.5 * (steps[1:] + steps[:-1])
    dist = np.where(change, np.abs(mid)[None, :], np.inf)
    k = np.argmin(dist, axis=1)
    ok = np.isfinite(dist[np.arange(len(chain)), k])
    v0 = v[np.arange(len(chain)), k]
    v1 = v[np.arange(len(chain)), k + 1]
    frac = np.where(ok, v0 / np.where(v0 != v1, v0 - v1, 1.0), 0.0)
    s = np.where(ok, steps[k] + frac * (steps[1] - steps[0]), 0.0)
    return chain + s[:, None] * normal


def test_the_subpixel_boundary_is_the_numpy_searchs_bit_for_bit(shared_dir):
    """Every contour of the samples and of random (blurred) noise at three thresholds: the
    compiled probe maps and crossing search give the numpy search's points exactly, and a
    point with no crossing within reach stays where it was."""
    import cv2

    from solver.raster import outline

    rng = np.random.default_rng(5)
    images = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in sorted((shared_dir / "raster-samples").glob("*.png"))]
    for k in range(12):
        img = rng.integers(0, 256, (30 + k, 45)).astype(np.uint8)
        images.append(cv2.GaussianBlur(img, (0, 0), 1.5) if k % 2 else img)
    chains = 0
    for gray in images:
        grayf = gray.astype(np.float32)
        for level in (127.5, 90.0, 200.0):
            found = outline.find(gray < level)
            for chain, hole in zip(found[0], found[1], strict=True):
                if len(chain) < 3:
                    continue
                assert np.array_equal(outline.subpixel(chain, grayf, level, True, hole),
                                      _subpixel_reference(chain, grayf, level, hole))  # fmt: skip
                chains += 1
    assert chains > 500
    # a flat image has no crossing: the chain stays
    square = np.array([[5.5, 5.5], [6.5, 5.5], [6.5, 6.5], [5.5, 6.5]])
    flat = np.full((12, 12), 50.0, np.float32)
    assert np.array_equal(outline.subpixel(square, flat, 127.5, True), square)


@pytest.mark.parametrize(
    ("hole", "top", "height"),
    [(False, 10.0, 1.2), (False, 10.1, 1.0), (False, 10.2, 1.0), (False, 10.7, 1.2), (False, 10.9, 1.0),
     (True, 10.2, 1.0), (True, 10.0, 1.5)],
)  # fmt: skip
def test_the_subpixel_search_keeps_both_edges_of_a_one_pixel_stroke(hole, top, height):
    """An anti-aliased bar a pixel or two thick (area coverage, its long sides at ``top`` and
    ``top + height``), as ink or as the ground of a hole in ink: the traced boundary keeps both
    long sides on their own edges, each within 0.3 px, so the traced thickness is within 0.35
    px of the bar's. The boundary pixels' centres lie mid-stroke, and the nearest crossing of
    the level either way had put both sides of each of these ink bars on one edge (a
    thickness of 0; glyphs' hairlines pinched shut)."""
    from solver.raster import binarize, outline

    rows = np.arange(24, dtype=float)[:, None]
    cover = np.clip(np.minimum(rows + 1.0, top + height) - np.maximum(rows, top), 0.0, 1.0)
    bar = np.zeros((24, 60))
    bar[:, 5:55] = cover
    gray = np.round(255.0 * (bar if hole else 1.0 - bar)).astype(np.uint8)
    if hole:  # the bar is a slot in a block of ink
        gray[2:22, 2:58] = np.minimum(gray[2:22, 2:58], np.round(255.0 * bar[2:22, 2:58]).astype(np.uint8))
        gray[:2], gray[22:], gray[:, :2], gray[:, 58:] = 255, 255, 255, 255
    level = 128
    edge = binarize.edge_level(gray, level)
    traced = [c for c in outline.trace(gray < level, gray, edge, 0.4) if c.hole == hole]
    assert len(traced) == 1
    pts = traced[0].points
    mid = pts[(pts[:, 0] > 15) & (pts[:, 0] < 45)]
    upper, lower = mid[mid[:, 1] < top + height / 2], mid[mid[:, 1] >= top + height / 2]
    assert len(upper) > 30 and len(lower) > 30
    assert np.abs(upper[:, 1] - top).max() < 0.3, upper[:, 1]
    assert np.abs(lower[:, 1] - (top + height)).max() < 0.3, lower[:, 1]
    assert abs((lower[:, 1].mean() - upper[:, 1].mean()) - height) < 0.35


def _coverage_ring(cx: float, cy: float, inner: float, outer: float, size: int = 60, ss: int = 16) -> np.ndarray:
    """Black ink on white: the ring inner ≤ r ≤ outer around (cx, cy), each pixel's gray by its
    covered area (``ss`` × ``ss`` samples), as anti-aliased rendering gives it."""
    o = (np.arange(ss) + 0.5) / ss
    at = (np.arange(size)[:, None] + o[None, :]).ravel()
    d = np.hypot(at[None, :] - cx, at[:, None] - cy)
    cover = ((d >= inner) & (d <= outer)).reshape(size, ss, size, ss).mean(axis=(1, 3))
    return np.round(255.0 * (1.0 - cover)).astype(np.uint8)


@pytest.mark.parametrize("inner", [8.5, 8.8, 6.0])
def test_thin_anti_aliased_rings_are_traced_at_half_coverage(inner):
    """A ring of outer radius 10 px and width 1.2–4 px, anti-aliased by area: its outer boundary
    and its hole's are traced at their radii within 0.06 px on average. The edge level is
    halfway between solid ink and bare ground (``binarize.edge_level``); halfway between the
    mean ink and ground gray, as before session 41, the partly covered pixels of a thin ring
    pulled it to ~154–160 and both boundaries 0.13–0.22 px outward of the ink."""
    from solver.raster import binarize, outline

    cx, cy = 30.3, 30.7
    gray = _coverage_ring(cx, cy, inner, 10.0)
    level = binarize.ink_threshold(gray, None)
    traced = outline.trace(gray < level, gray, binarize.edge_level(gray, level), 0.2)
    assert sorted(c.hole for c in traced) == [False, True]
    for c in traced:
        r = np.hypot(c.points[:, 0] - cx, c.points[:, 1] - cy)
        assert abs(r.mean() - (inner if c.hole else 10.0)) < 0.06, (c.hole, r.mean())


def test_the_edge_level_of_binary_ink_is_the_pixel_edge():
    """0 / 255 ink: halfway, 127.5, at Otsu's level (1) or any other between the two."""
    from solver.raster import binarize

    gray = np.full((20, 20), 255, np.uint8)
    gray[5:12, 4:15] = 0
    for level in (binarize.ink_threshold(gray, None), 100, 200):
        assert binarize.edge_level(gray, level) == 127.5
    assert binarize.edge_level(np.full((5, 5), 255, np.uint8), 128) == 127.5  # no ink: level − 0.5


def test_corners_placed_in_one_pass_are_the_per_corner_ones_bit_for_bit():
    """fit.corner_positions is one polyline.meet per corner (the form until session 25; compiled
    since session 39), on random noisy polygons, open and closed, large and glyph-sized, with
    corners near an open trace's ends (short sides: kept in place) and near each other (a side
    stops ``near`` samples short of the next corner, since session 30; a square end's short
    side takes its middle samples)."""
    rng = np.random.default_rng(11)
    for trial in range(90):
        closed = bool(trial % 2)
        corners_xy = rng.uniform(0, 200 if trial < 60 else 12, (int(rng.integers(3, 7)), 2))  # then glyph-sized
        ring = np.vstack([corners_xy, corners_xy[:1]]) if closed else corners_xy
        pts = polyline.resample(ring, False, 0.5) + rng.normal(scale=0.2, size=(1, 2))
        pts = pts + rng.normal(scale=0.15, size=pts.shape)
        n = len(pts)
        corners = sorted({int(i) for i in rng.integers(0, n, 6)})
        # the pipeline's own (outline: zone 6 samples, 3 zones, 3 px), and smaller ones
        near, far, shift = (2, 6, 2.5) if trial < 30 else (6, 18, 3.0) if trial < 60 else (int(rng.integers(2, 7)), 18, 3.0)
        batched = fit.corner_positions(pts, corners, closed, near, far, shift)
        for q, i in enumerate(corners):
            sides = []
            for sign in (-1, 1):
                start, reach = near, far
                k = q + sign
                if len(corners) > 1 and (closed or 0 <= k < len(corners)):
                    gap = (sign * (corners[k % len(corners)] - i)) % n
                    reach = min(far, gap - near)
                    if reach - near < 2:
                        start = max(1, min(near // 2, (gap - 3) // 2))
                        reach = gap - start
                j = i + sign * np.arange(start, reach + 1)
                j = j % n if closed else j[(j >= 0) & (j < n)]
                sides.append(pts[j] if len(j) >= 3 else None)
            want = pts[i]
            if sides[0] is not None and sides[1] is not None:
                hit = polyline.meet(sides[0], sides[1], 10.0)
                if hit is not None and np.hypot(*(hit - pts[i])) <= shift:
                    want = hit
            assert np.array_equal(batched[q], want), (trial, i)
            lone = fit.corner_positions(pts, [i], closed, near, far, shift)[0]
            assert np.array_equal(fit.corner_position(pts, i, closed, near, far, shift), lone)


def test_pieces_normals_filtered_together_are_each_pieces_own_bit_for_bit():
    """fit.open_trace_normals (one filter call for a path's pieces) against trace_normals of
    each piece alone, pieces of 1 to 400 samples (shorter than the filter included)."""
    rng = np.random.default_rng(2)
    pieces = [np.cumsum(rng.normal(size=(int(m), 2)), axis=0) * 3 for m in (1, 2, 5, 8, 9, 17, 40, 400)]
    pieces += [np.cumsum(rng.normal(size=(int(rng.integers(1, 60)), 2)), axis=0) for _ in range(20)]
    for got, p in zip(fit.open_trace_normals(pieces), pieces, strict=True):
        assert np.array_equal(got, fit.trace_normals(p, False))
    assert fit.open_trace_normals([]) == []


def test_a_forked_child_starts_its_own_fit_threads(shared_dir):
    """The fit's thread pool of a process that forks is not the child's (its threads stayed in
    the parent): a child's vectorize starts a pool of its own and finishes, with the parent's
    answer."""
    import multiprocessing

    import cv2

    from solver.raster.pipeline import VectorizeOptions, vectorize

    gray = cv2.imread(str(shared_dir / "raster-samples" / "syn_star_filled.png"), cv2.IMREAD_GRAYSCALE)
    opts = VectorizeOptions(mode="outline")
    old = fit.FIT_THREADS
    fit.FIT_THREADS = 2
    try:
        svg = vectorize(gray, opts)["svg"]
        assert fit._THREADS is not None  # the parent's pool exists before the fork
        with multiprocessing.get_context("fork").Pool(1) as pool:
            child = pool.apply_async(vectorize, (gray, opts)).get(timeout=120)
    finally:
        fit.FIT_THREADS = old
    assert child["svg"] == svg


def _count_simplify_outcomes(monkeypatch) -> list[tuple[str, int]]:
    """The outcomes of every compiled removal and polish call (``simplify_loop``) from here on."""
    from solver.raster import simplify_loop

    outcomes: list[tuple[str, int]] = []
    for name in ("prune", "polish"):
        real = getattr(simplify_loop, name)

        def counted(*args, _real=real, _name=name):
            got = _real(*args)
            outcomes.append((_name, int(got[0])))
            return got

        monkeypatch.setattr(simplify_loop, name, counted)
    return outcomes


@pytest.mark.parametrize("name", ["sk_horse", "syn_sketch_junctions", "syn_wobbly_loop"])
def test_compiled_simplify_gives_the_python_codes_answer_bit_for_bit(monkeypatch, shared_dir, name):
    """``simplify``'s removals and polishes in compiled calls (``simplify_loop``, on the fit
    threads) against the Python code alone (the κ loop compiled in both): the same points,
    segments, SVG and diagnostics (solver steps included), number for number, at the default
    tolerance and a tighter one; and the compiled calls did the work."""
    import cv2

    from solver.raster import simplify_loop
    from solver.raster.pipeline import VectorizeOptions

    gray = cv2.imread(str(shared_dir / "raster-samples" / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
    for tolerance in (1.0, 0.5):
        opts = VectorizeOptions(mode="outline", tolerance=tolerance, simplify=True)
        python, compiled, outcomes = _vectorize_both(monkeypatch, gray, opts, "COMPILED_SIMPLIFY",
                                                     _count_simplify_outcomes)  # fmt: skip
        _same_answers(python, compiled)
        done = [kind for kind, outcome in outcomes if outcome == simplify_loop.DONE]
        assert done.count("prune") > 0 and done.count("polish") > 0, outcomes
        # handed back: a polish whose trial positions no warm or cold refit solves (solver.fit's
        # fallbacks then), and the removal trial it was in (the wobbly loop at 0.5 px: 2 of 8)
        bailed = [kind for kind, outcome in outcomes if outcome == simplify_loop.BAILED]
        assert len(bailed) <= 0.3 * len(outcomes), outcomes


def test_a_removal_the_compiled_code_hands_back_is_tried_in_python(monkeypatch):
    """A removal that leaves three collinear points is a refit the fast path leaves to
    ``solver.fit`` (its straight closed form): the compiled removals hand that trial back, the
    Python code makes it (and keeps it: the line is within tolerance), and the answer is the
    one of the Python code alone."""
    from solver.raster import simplify_loop

    pts = np.column_stack([np.arange(0.0, 60.0, 0.5), np.zeros(120)])
    pts[:, 1] += 0.2 * np.sin(pts[:, 0] / 3.0)
    idx = [0, 30, 60, 119]
    sharp = np.ones(len(pts))
    sharp[30] = 0.0  # tried first
    check = np.ones(len(pts))
    answers = []
    outcomes = _count_simplify_outcomes(monkeypatch)
    for compiled in (False, True):
        monkeypatch.setattr(fit, "COMPILED_SIMPLIFY", compiled)
        where = pts.copy()
        where[[0, 60, 119], 1] = 0.0
        where[30, 1] = 0.4
        curve = fit._refit(where[idx], False, "kappa", {}, None)
        d = fit.nearest(curve, pts, fit.trace_normals(pts, False), idx)[0]
        got, final, dist, _, stopped = fit._prune(pts, where, list(idx), False, "kappa", {}, 1.0, sharp, check, None,
                                                 curve, d, curve.state)  # fmt: skip
        answers.append((got.controls.tolist(), final, dist.tolist(), where.tolist(), stopped))
    assert ("prune", simplify_loop.BAILED) in outcomes
    assert 30 not in answers[1][1]  # the point that made the curve bend was dropped: a straight line
    assert answers[0] == answers[1]


def test_simplify_does_not_repeat_a_hopeless_removal_with_the_same_neighbours(monkeypatch, shared_dir):
    """A removal trial that left the curve beyond PRUNE_HOPELESS × the tolerance over the span
    the point leaves is not made again while the point keeps both neighbours; every other
    trial is, and the horse's outline comes out as without that rule: the same points."""
    import cv2

    from solver.raster.pipeline import VectorizeOptions, vectorize

    gray = cv2.imread(str(shared_dir / "raster-samples" / "sk_horse.png"), cv2.IMREAD_GRAYSCALE)
    opts = VectorizeOptions(mode="outline", simplify=True)
    trial = fit._prune_trial
    answers, tries = [], []
    for hopeless in (fit.PRUNE_HOPELESS, np.inf):
        seen: list[tuple[int, int, int, int, float]] = []

        def recorded(pts, normals, where, idx, kept, i, *rest, seen=seen):
            got, near = trial(pts, normals, where, idx, kept, i, *rest)
            seen.append((id(pts), i, *rest[-1], near))
            return got, near

        monkeypatch.setattr(fit, "_prune_trial", recorded)
        monkeypatch.setattr(fit, "PRUNE_HOPELESS", hopeless)
        with fit.python_code():
            answers.append(vectorize(gray, opts))
        tries.append(seen)
    hopeless_first: set[tuple[int, int, int, int]] = set()
    for piece, i, a, b, near in tries[0]:
        assert (piece, i, a, b) not in hopeless_first
        if near > fit.PRUNE_HOPELESS * 1.0:
            hopeless_first.add((piece, i, a, b))
    # the rule spares trials (repeats of hopeless ones made without it) and changes nothing here
    assert len(tries[0]) < 0.9 * len(tries[1])
    assert [p["points"] for p in answers[0]["paths"]] == [p["points"] for p in answers[1]["paths"]]
    assert all(p["diagnostics"]["within_tolerance"] for p in answers[0]["paths"])


@pytest.mark.parametrize("blur", [0.0, 0.5, 1.0, 1.5, 2.0])
def test_edge_blur_measures_the_gaussian_blur_of_the_ink_edge(blur):
    """A filled circle of radius 30 px drawn anti-aliased (area coverage), blurred by a Gaussian of
    0–2 px: ``outline.edge_blur`` along its traced outline is √(b² + 0.5²) within 0.12 px (the 0.5
    px of sharp anti-aliased ink: its gray rises across about one pixel), at contrasts 255 and 100
    (ink at gray 0 or 155): what the rounded-corner test allows a sharp corner's trace for."""
    import cv2

    from solver.raster import binarize, outline

    cover = _coverage_ring(40.3, 39.6, 0.0, 30.0, size=80)
    for ink in (0, 155):
        gray = np.round(255.0 - (255.0 - ink) * (255.0 - cover.astype(float)) / 255.0).astype(np.uint8)
        if blur > 0.0:
            gray = cv2.GaussianBlur(gray, (0, 0), blur)
        level = binarize.ink_threshold(gray, None)
        edge, contrast = binarize.edge_and_contrast(gray, level)
        assert abs(contrast - (255.0 - ink)) <= 2.0, contrast
        (traced,) = outline.trace(gray < level, gray, edge, 0.8, contrast=contrast)
        expected = float(np.hypot(blur, 0.5))
        assert abs(traced.blur - expected) < 0.12, (ink, traced.blur, expected)
    gray = np.where(cover < 128, 0, 255).astype(np.uint8)  # two-level: a pixel's own step
    level = binarize.ink_threshold(gray, None)
    edge, contrast = binarize.edge_and_contrast(gray, level)
    (traced,) = outline.trace(gray < level, gray, edge, 1.5, contrast=contrast)
    assert 0.3 < traced.blur < 0.55, traced.blur
    assert np.isnan(outline.trace(gray < level, gray, edge, 1.5)[0].blur)  # not measured without a contrast


@pytest.mark.parametrize("radius", [0.0, 1.5, 4.0])
@pytest.mark.parametrize("closed", [False, True])
def test_corner_roundings_measure_the_fillet_and_the_turn(radius, closed):
    """Two straight sides meeting at a right angle at the origin, rounded by a circular fillet of
    ``radius``, sampled every 0.5 px: the distance from the vertex to the trace is r (√2 − 1) and
    cos(φ/2) is cos 45° (the turn measured between the samples 12 px either way along the sides)."""
    step = 0.5
    arc = np.linspace(1.5 * np.pi, np.pi, max(2, int(np.ceil(radius * np.pi / 2 / step))))[1:-1]
    lead = np.column_stack([np.arange(20.0, radius, -step), np.zeros(int(np.ceil((20.0 - radius) / step)))])
    bend = np.column_stack([radius + radius * np.cos(arc), radius + radius * np.sin(arc)]) if radius else np.zeros((1, 2))
    tail = np.column_stack([np.zeros(int(np.ceil((20.0 - radius) / step))), np.arange(radius, 20.0, step)])
    pts = np.vstack([lead, bend if radius else np.zeros((0, 2)), tail])
    if closed:  # the corner's far side closed by a diagonal back to the start
        pts = np.vstack([pts, np.linspace(pts[-1], pts[0], 60)[1:-1]])
    corner = int(np.argmin(np.hypot(pts[:, 0] - radius * (1 - np.sqrt(0.5)), pts[:, 1] - radius * (1 - np.sqrt(0.5)))))
    dist, half = fit._corner_roundings(pts, np.array([corner]), np.zeros((1, 2)), closed, 24)
    assert abs(dist[0] - radius * (np.sqrt(2.0) - 1.0)) < 0.02, dist
    assert abs(half[0] - np.sqrt(0.5)) < 1e-3, half
