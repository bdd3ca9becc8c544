import numpy as np
import pytest

import solver
from solver import DegenerateCurveError, InvalidOptionError, InvalidPointsError
from tests.conftest import reference_curves

# Measured G2 mismatch is limited by the conditioning of sliver segments next to boundary
# solutions (|Δ| of two nearly parallel edges of length ~1e-6): 1e-5 relative, not 1e-12.
G2_TOL = 1e-5


def assert_kappa_properties(curve, points, interp_tol=1e-9, g2_tol=G2_TOL, vertex_tol=1e-10, peak_tol=1e-9):
    d = curve.diagnostics
    pts = np.asarray(points, float)
    diag = np.hypot(*(pts.max(0) - pts.min(0)))
    assert d.converged, d.status
    assert d.max_interpolation_error <= interp_tol * diag + 4 * np.spacing(np.abs(pts).max())
    assert d.off_point_peaks == []
    # every peak is located (by bisection on the exact d|κ|/dt) on its input point
    assert all(p.distance <= peak_tol for p in d.peaks), max(p.distance for p in d.peaks)
    # G1 is exact up to the rounding of the control points themselves (large offsets)
    ctrl = curve.controls
    shortest = np.min(np.hypot(*(ctrl[:, 1] - ctrl[:, 2]).T)) or 1.0
    assert d.max_g1_angle <= 1e-9 + 8 * np.spacing(np.abs(ctrl).max()) / shortest
    assert d.max_curvature_mismatch <= g2_tol
    for j in d.joins:
        if not j.inflection and not j.straight:
            assert np.sign(j.curvature_before) == np.sign(j.curvature_after)
    assert d.residuals["interpolation"] <= 1e-10
    assert d.residuals["vertex"] <= vertex_tol


def test_readme_example_has_the_published_middle_control_points():
    curve = solver.fit([(-1, 0), (0, 1), (1, 0), (2, 1)])
    assert np.allclose(curve.controls[0, 1], [-0.08187, 1.71183], atol=5e-6)
    assert np.allclose(curve.controls[1, 1], [1.08187, -0.711831], atol=5e-6)
    assert_kappa_properties(curve, [(-1, 0), (0, 1), (1, 0), (2, 1)])
    # the points are the curvature peaks, and the peak locations were found by sampling
    assert [p.point for p in curve.diagnostics.peaks] == [1, 2]


@pytest.mark.parametrize(("name", "shape"), reference_curves(), ids=[n for n, _ in reference_curves()])
def test_reference_shape_converges_with_all_properties(name, shape):
    curve = solver.fit(shape["points"], shape["closed"])
    assert_kappa_properties(curve, shape["points"])
    assert curve.diagnostics.iterations < 200


def test_closed_curve_is_periodic_and_interpolates_every_point():
    ang = np.linspace(0, 2 * np.pi, 7, endpoint=False)
    pts = np.c_[np.cos(ang) * (1 + 0.3 * np.sin(3 * ang)), np.sin(ang)]
    curve = solver.fit(pts, closed=True)
    assert len(curve.controls) == 7
    assert np.allclose(curve.controls[-1, 2], curve.controls[0, 0], atol=1e-15)
    assert_kappa_properties(curve, pts)
    assert curve.svg_path_closed if hasattr(curve, "svg_path_closed") else curve.to_svg(False).endswith("Z")


def test_open_curve_keeps_its_ends():
    pts = [(0, 0), (1, 2), (3, 1), (4, 3), (6, 0)]
    curve = solver.fit(pts)
    assert np.array_equal(curve.controls[0, 0], [0, 0])
    assert np.array_equal(curve.controls[-1, 2], [6, 0])
    assert len(curve.controls) == 3


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize(("scale", "offset", "tol"), [(1e-6, (0.0, 0.0), 1e-9), (1.0, (1e6, -2e6), 1e-6)])
def test_similarity_transform_moves_the_curve_the_same_way(closed, scale, offset, tol):
    # tol is relative to the shape: with an offset of 1e6 the input itself is rounded to
    # ulp(2e6) ≈ 5e-10, which the solution may amplify by its conditioning
    rng = np.random.default_rng(3)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 9))
    pts = np.c_[np.cos(ang), np.sin(ang)] * rng.uniform(0.5, 1, (9, 1))
    base = solver.fit(pts, closed)
    th = 0.7
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    moved_pts = pts @ rot.T * scale + np.array(offset)
    moved = solver.fit(moved_pts, closed)
    expected = base.controls @ rot.T * scale + np.array(offset)
    assert np.max(np.abs(moved.controls - expected)) <= tol * scale
    assert_kappa_properties(moved, moved_pts)


def test_huge_offset_and_tiny_scale_still_interpolate():
    pts = np.array([(0, 0), (1, 2), (3, 1), (4, 3), (6, 0)], float) * 1e-6 + 1e6
    curve = solver.fit(pts)
    # the input itself is only known to ulp(1e6) ≈ 1.2e-10: that is the floor
    assert curve.diagnostics.max_interpolation_error <= 4 * np.spacing(1e6)
    assert curve.diagnostics.converged


def test_two_points_open_give_a_line():
    curve = solver.fit([(0, 0), (3, 4)])
    assert curve.kinds == ("line",)
    assert curve.segments == [{"type": "line", "points": [[0.0, 0.0], [3.0, 4.0]]}]
    assert curve.to_svg(False) == "M 0 0 L 3 4"


def test_three_points_closed_is_the_smallest_closed_curve():
    curve = solver.fit([(0, 0), (1, 0), (0, 1)], closed=True)
    assert_kappa_properties(curve, [(0, 0), (1, 0), (0, 1)])
    assert len(curve.diagnostics.inflections) == 0


def test_consecutive_duplicates_are_merged_and_reported():
    pts = [(0, 0), (1, 2), (1, 2), (3, 1), (4, 3), (4, 3 + 1e-13), (6, 0)]
    curve = solver.fit(pts)
    d = curve.diagnostics
    assert d.merged == [2, 5]
    assert len(curve.controls) == 3
    assert d.points[2].merged_into == 1 and d.points[5].merged_into == 4
    assert d.points[2].segment == d.points[1].segment
    assert_kappa_properties(curve, pts)


def test_closing_point_equal_to_the_first_is_merged():
    pts = [(0, 0), (2, 0), (2, 2), (0, 2), (0, 0)]
    curve = solver.fit(pts, closed=True)
    assert curve.diagnostics.merged == [4]
    assert len(curve.controls) == 4


def test_all_points_equal_is_a_degenerate_input():
    with pytest.raises(DegenerateCurveError, match="coincide"):
        solver.fit([(1, 1), (1, 1), (1, 1)])


def test_duplicates_leaving_too_few_points_are_invalid():
    with pytest.raises(InvalidPointsError, match="distinct"):
        solver.fit([(0, 0), (1, 1), (1, 1), (0, 0)], closed=True)


def test_collinear_open_points_give_a_straight_curve():
    pts = [(0, 0), (1, 1), (3, 3), (3.5, 3.5)]
    curve = solver.fit(pts)
    d = curve.diagnostics
    assert d.straight and d.converged
    assert d.max_interpolation_error <= 1e-15
    assert d.peaks == []
    k = curve.curvature(np.linspace(0, 2, 50))
    assert np.all(k == 0)


def test_points_within_rounding_distance_of_a_line_give_a_straight_curve():
    # 1e-9 of the size off a line (a guide-snapped path through float noise): the κ-curve's
    # curvature maxima cannot be placed in float64 there; this used to run 5,000 iterations
    # and return max-iterations or curvature-minimum on 98% of such inputs
    rng = np.random.default_rng(4)
    x = np.linspace(0.0, 1.0, 9)
    base = np.column_stack([x, 1e-9 * rng.normal(size=9)])
    rot = np.array([[0.6, -0.8], [0.8, 0.6]])
    pts = base @ rot.T * 700.0 + np.array([-350.0, 820.0])
    curve = solver.fit(pts)
    d = curve.diagnostics
    assert d.straight and d.converged and d.iterations == 0
    diag = float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0))))
    assert 0.0 < d.max_interpolation_error <= 1e-7 * diag
    # straight pieces: |κ| is rounding (the controls are collinear in the unit box)
    assert np.abs(curve.curvature(np.linspace(0, len(curve.controls), 200))).max() * diag <= 1e-9
    assert d.peaks == []
    assert any("lie within" in note and "of one line" in note for note in d.notes)
    # the threshold is an option: asked for exactly collinear only, the solver is tried
    strict = solver.fit(pts, collinear_tolerance=1e-12).diagnostics
    assert not strict.straight and strict.iterations > 0


def test_near_straight_segments_converge_at_the_rounding_floor():
    # 7e-7 of the size off a line: above the collinear tolerance, so solved as a κ-curve; its
    # nearly straight segments place their vertex parameter only to rounding, so Newton steps
    # kept moving by 1e-10–1e-8 at a merit of 1e-20 and the solve ran to max_iterations
    # (vertex residual 0.72); it now stops there and says so
    pts = [[100.584508, 559.949488], [134.147463, 580.159038], [280.478754, 668.27041],
           [289.410932, 673.648931], [329.232945, 697.627692], [389.948116, 734.186308]]  # fmt: skip
    curve = solver.fit(pts)
    d = curve.diagnostics
    assert d.converged and not d.straight
    assert d.iterations < 1000
    assert d.residuals["vertex"] <= 1e-3
    assert d.max_interpolation_error <= 1e-10
    assert any("rounding floor" in note for note in d.notes)
    # an ordinary curve converges by the step criterion and carries no such note
    plain = solver.fit([(0, 0), (1, 2), (3, 1), (4, 3)]).diagnostics
    assert plain.converged and not any("rounding floor" in note for note in plain.notes)


def test_collinear_points_that_reverse_are_degenerate():
    with pytest.raises(DegenerateCurveError, match="reverse"):
        solver.fit([(0, 0), (2, 0), (1, 0)])
    with pytest.raises(DegenerateCurveError, match="collinear"):
        solver.fit([(0, 0), (1, 0), (2, 0)], closed=True)


def test_a_collinear_run_inside_a_curve_is_solved():
    pts = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 1), (3, 3), (0, 2)]
    curve = solver.fit(pts, closed=True)
    assert_kappa_properties(curve, pts)


def test_near_duplicates_above_the_merge_tolerance_are_kept():
    pts = [(0, 0), (1, 2), (1 + 1e-7, 2), (3, 1), (4, 3), (6, 0)]
    curve = solver.fit(pts)
    assert curve.diagnostics.merged == []
    assert len(curve.controls) == 4
    assert curve.diagnostics.max_interpolation_error <= 1e-9 * 7


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_points_are_rejected(bad):
    with pytest.raises(InvalidPointsError, match="finite") as info:
        solver.fit([(0, 0), (1, bad), (2, 0)])
    assert info.value.indices == [1]


@pytest.mark.parametrize("pts", [[(0, 0)], [], [[0, 0, 0], [1, 1, 1]], "abc", [[0, "x"], [1, 1]]])
def test_malformed_points_are_rejected(pts):
    with pytest.raises(InvalidPointsError):
        solver.fit(pts)


def test_too_few_points_for_a_closed_curve():
    with pytest.raises(InvalidPointsError, match="at least 3"):
        solver.fit([(0, 0), (1, 1)], closed=True)


def test_unknown_option_and_family_are_rejected_by_name():
    with pytest.raises(InvalidOptionError, match="bogus") as info:
        solver.fit([(0, 0), (1, 1), (2, 0)], bogus=1)
    assert info.value.field == "options.bogus"
    with pytest.raises(InvalidOptionError, match="unknown family"):
        solver.fit([(0, 0), (1, 1), (2, 0)], family="spline")
    with pytest.raises(InvalidOptionError, match="tolerance"):
        solver.fit([(0, 0), (1, 1), (2, 0)], tolerance=2.0)


def test_boundary_solution_is_solved_exactly_and_reported():
    # an x-monotone zig-zag whose solution puts t_i on a bound (DESIGN.md §3.9)
    rng = np.random.default_rng(11)
    found = 0
    for _ in range(20):
        x = np.cumsum(rng.uniform(0.2, 1, 12))
        pts = np.c_[x, rng.uniform(-1, 1, 12)]
        curve = solver.fit(pts)
        d = curve.diagnostics
        if not d.boundary_points:
            continue
        found += 1
        assert_kappa_properties(curve, pts)
        for i in d.boundary_points:
            rep = d.points[i]
            assert rep.boundary and rep.t in (0.0, 1.0)
            # the point sits on a join; |κ| there is no peak but no peak is created elsewhere
            assert not rep.local_max
        # the plain iteration crawls on the same input
        plain = solver.fit(pts, method="plain", max_iterations=300)
        assert plain.diagnostics.iterations > d.iterations
    assert found >= 5


def test_plain_algorithm_1_at_60_iterations_is_not_converged_on_the_pumpkin():
    shape = dict(reference_curves())["salvipeter-ekcurves-pumpkin[0]"]
    plain = solver.fit(shape["points"], shape["closed"], method="plain", max_iterations=60)
    exact = solver.fit(shape["points"], shape["closed"])
    assert not plain.diagnostics.converged
    assert plain.diagnostics.residuals["vertex"] > 1e3 * max(exact.diagnostics.residuals["vertex"], 1e-16)


def test_warm_start_after_a_drag_converges_in_a_fraction_of_the_iterations():
    ang = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    pts = np.c_[np.cos(ang) * (1 + 0.2 * np.cos(5 * ang)), np.sin(ang) * (1 + 0.2 * np.cos(5 * ang))]
    cold = solver.fit(pts, closed=True)
    dragged = pts.copy()
    dragged[7] += (0.01, -0.015)
    cold2 = solver.fit(dragged, closed=True)
    warm = solver.fit(dragged, closed=True, state=cold.state)
    assert warm.diagnostics.warm_start == "used"
    assert warm.diagnostics.converged
    assert warm.diagnostics.iterations * 2 <= cold2.diagnostics.iterations
    assert np.allclose(warm.controls, cold2.controls, atol=1e-10)


def test_warm_start_for_another_point_count_is_ignored_and_said():
    cold = solver.fit([(0, 0), (1, 2), (3, 1), (4, 3)])
    curve = solver.fit([(0, 0), (1, 2), (3, 1), (4, 3), (6, 0)], state=cold.state.to_json())
    assert curve.diagnostics.warm_start.startswith("ignored")
    assert curve.diagnostics.converged


def test_malformed_warm_start_state_is_rejected():
    cold = solver.fit([(0, 0), (1, 2), (3, 1), (4, 3)])
    state = cold.state.to_json()
    state["parameters"] = [0.5, float("nan")]
    with pytest.raises(InvalidOptionError) as info:
        solver.fit([(0, 0), (1, 2), (3, 1), (4, 3)], state=state)
    assert info.value.field == "state.parameters"


def long_curve(n, closed):
    """A long design-like input: a feature every few points (not a dense sampling)."""
    rng = np.random.default_rng(0)
    if closed:
        a = np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(-0.2, 0.2, n) * 2 * np.pi / n
        r = 1 + 0.02 * np.sin(n / 4 * a) + 0.005 * rng.uniform(-1, 1, n)
        return np.c_[r * np.cos(a), r * np.sin(a)]
    x = np.cumsum(rng.uniform(0.8, 1.2, n))
    return np.c_[x, np.sin(x * np.pi / 2.0) * (1 + 0.2 * rng.uniform(-1, 1, n))]


@pytest.mark.parametrize("closed", [False, True])
def test_ten_thousand_points_converge(closed):
    pts = long_curve(10_000, closed)
    curve = solver.fit(pts, closed, samples=8)
    # Known gap (see README): at this size sliver segments next to the ~2,000 boundary
    # points hold the measured |κ| mismatch near 1e-4 and the vertex residual (in parameter
    # units, ill-conditioned on slivers) near 1e-4, peaks within 1e-8 of their points;
    # interpolation stays exact and no peak is off a point.
    assert_kappa_properties(curve, pts, g2_tol=1e-3, vertex_tol=1e-3, peak_tol=1e-6)
    assert len(curve.controls) == (10_000 if closed else 9_998)


def test_curve_evaluate_and_curvature_agree_with_segments():
    curve = solver.fit([(0, 0), (1, 2), (3, 1), (4, 3)])
    u = np.array([0.0, 0.5, 1.0, 1.25, 2.0])
    pts = curve.evaluate(u)
    assert np.allclose(pts[0], [0, 0]) and np.allclose(pts[-1], [4, 3])
    assert np.allclose(pts[2], curve.controls[1, 0])
    k = curve.curvature(np.array([1.0 + curve.diagnostics.points[2].t]))
    assert np.isclose(k[0], curve.diagnostics.points[2].curvature)
    with pytest.raises(ValueError, match="u"):
        curve.evaluate([-0.1])


def test_json_and_svg_exports_carry_exact_numbers():
    curve = solver.fit([(-1, 0), (0, 1), (1, 0), (2, 1)])
    data = curve.to_json()
    assert data["segments"][0]["type"] == "quadratic"
    first = data["segments"][0]["points"][1]
    assert first == curve.controls[0, 1].tolist()
    # every number of the path reads back as the control point it writes, bit for bit
    tokens = data["svg"]["path"].split()
    assert tokens[0] == "M" and tokens[3] == "Q" and set(tokens[3::5]) == {"Q"}
    written = [float(v) for i, v in enumerate(tokens) if i != 0 and i % 5 != 3]
    ctrl = curve.controls
    expected = [*ctrl[0, 0]] + [v for seg in ctrl for v in (*seg[1], *seg[2])]
    assert written == expected
    assert data["svg"]["document"].startswith("<svg")
    assert data["diagnostics"]["converged"] is True
    assert data["state"]["version"] == 1


def test_a_drag_with_warm_starts_converges_wherever_a_cold_start_does():
    # 50 points densely on a smooth loop (half of them boundary solutions), one dragged in
    # small steps with each answer's state sent back, as the playground does: warm starts
    # from a state whose active set no longer fits once cycled to max-iterations
    t = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    r = 220 + 40 * np.sin(3 * t) + 15 * np.cos(7 * t)
    pts = np.column_stack([400 + r * np.cos(t), 300 + r * np.sin(t)])
    state = None
    notes = set()
    for k in range(120):
        pts[25] += [0.8 * np.cos(k / 10), 0.8 * np.sin(k / 10)]
        curve = solver.fit(pts.round(2), closed=True, state=state)
        assert curve.diagnostics.converged, (k, curve.diagnostics.status, curve.diagnostics.warm_start)
        notes.add(curve.diagnostics.warm_start.split(":")[0])
        state = curve.state
    assert "used" in notes


def test_small_drags_next_to_boundary_solutions_converge_in_a_few_warm_steps():
    # 20 points on a three-lobed loop: 6 of them boundary solutions (t at a segment end, the
    # segment nearly degenerate). Near them the merit's line search used to reject Newton
    # steps aimed at the solution and crawl (up to 276 steps for a 0.05 px drag); the
    # watchdog (local_global.RELAXED_STEPS) takes them whole
    t = np.linspace(0, 2 * np.pi, 20, endpoint=False)
    r = 100 + 20 * np.sin(3 * t)
    pts = np.column_stack([r * np.cos(t), r * np.sin(t)])
    curve = solver.fit(pts, closed=True)
    assert len(curve.diagnostics.boundary_points) >= 4
    rng = np.random.default_rng(8)
    for k in range(60):
        pts = pts.copy()
        pts[k % 20] += rng.normal(0, 0.05, 2)
        curve = solver.fit(pts, closed=True, state=curve.state, measure=False)
        assert curve.diagnostics.converged and curve.diagnostics.warm_start == "used"
        assert curve.diagnostics.iterations <= 30, (k, curve.diagnostics.iterations)


@pytest.mark.parametrize("closed", [True, False])
def test_compiled_peak_search_agrees_with_the_general_one(closed):
    """find_peaks evaluates polynomial segments in closed form and locates a quadratic's
    maximum in closed form; the same segments as rational ones with w = 1 (the same curves,
    evaluated through the basis series and located by root finding) give the same peaks."""
    from solver import bases
    from solver.diagnostics import find_peaks
    from solver.segments import SegmentSet
    from tests.solver.test_family_properties import _sample

    rng = np.random.default_rng(11)
    for _ in range(20):
        pts = _sample(rng, closed)
        curve = solver.fit(pts, closed)
        poly = curve.segment_set
        as_rational = SegmentSet(curve.controls, bases.RATIONAL, np.ones(len(curve.controls)))
        args = (closed, pts, curve.segment_of_point, curve.t_of_point, 64, 1.0, 1e-6, np.arange(len(pts)))
        a, b = find_peaks(poly, *args), find_peaks(as_rational, *args)
        assert [p.point for p in a] == [p.point for p in b]
        assert a  # every sample curve has a |κ| maximum
        for p, q in zip(a, b, strict=True):
            assert abs(p.u - q.u) <= 1e-9 and abs(p.curvature - q.curvature) <= 1e-9 * abs(q.curvature)


def test_refit_kappa_is_fit_without_diagnostics_and_says_none_where_fit_must_decide():
    """Warm and cold, the fast path gives fit's controls bit for bit."""
    from solver.fitting import refit_kappa

    rng = np.random.default_rng(5)
    for closed, n in ((True, 12), (False, 9)):
        t = np.linspace(0, 2 * np.pi if closed else 2.5, n, endpoint=not closed)
        pts = np.column_stack([60 * np.cos(t), 40 * np.sin(t)]) + rng.normal(0, 1.0, (n, 2))
        base = solver.fit(pts, closed=closed)
        moved = pts + rng.normal(0, 0.2, pts.shape)
        full = solver.fit(moved, closed=closed, state=base.state)
        got = refit_kappa(moved, closed, base.state)
        assert got is not None and full.diagnostics.warm_start == "used"
        ctrl, state, steps = got
        assert np.array_equal(ctrl, full.controls)  # the same solve, bit for bit
        assert steps == full.diagnostics.iterations > 0
        assert np.array_equal(state.parameters, full.state.parameters)
        cold = refit_kappa(moved, closed, None)  # no state: fit's cold solve
        fresh = solver.fit(moved, closed=closed)
        assert cold is not None and np.array_equal(cold[0], fresh.controls)
        assert cold[2] == fresh.diagnostics.iterations
    # where fit would merge, go straight, or ignore the state, the fast path declines
    bent = np.array([(0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (3.0, 1.0), (4.0, 0.0)])
    five = solver.fit(bent).state
    line = np.column_stack([np.arange(5.0), np.zeros(5)])
    assert refit_kappa(bent + 0.01, False, five) is not None
    assert refit_kappa(line, False, five) is None  # straight: fit's closed form
    doubled = np.vstack([pts[:3], pts[2:3], pts[3:-1]])  # 9 points, two of them coincident
    assert len(doubled) == len(pts) and refit_kappa(doubled, False, base.state) is None
    assert refit_kappa(pts[:-1], False, base.state) is None  # the state is for 9 points
    bad = pts.copy()
    bad[2, 0] = np.nan
    assert refit_kappa(bad, False, base.state) is None


@pytest.mark.parametrize("family, a", [("epsilon-trig", 0.75), ("epsilon", 0.8)])
def test_refit_family_is_fit_without_diagnostics(family, a):
    """Warm and cold, the εκ fast path gives fit's segments and state bit for bit; None where fit decides first."""
    from solver.fitting import refit_family

    rng = np.random.default_rng(6)
    for closed, n in ((True, 12), (False, 9)):
        t = np.linspace(0, 2 * np.pi if closed else 2.5, n, endpoint=not closed)
        pts = np.column_stack([60 * np.cos(t), 40 * np.sin(t)]) + rng.normal(0, 1.0, (n, 2))
        base = solver.fit(pts, closed=closed, family=family, a=a)
        moved = pts + rng.normal(0, 0.2, pts.shape)
        for state in (base.state, None):
            full = solver.fit(moved, closed=closed, family=family, a=a, state=state, measure=False, max_iterations=900)
            got = refit_family(moved, closed, family, {"a": a}, state, 900)
            assert got is not None and full.diagnostics.converged
            assert np.array_equal(got.controls, full.controls)
            assert got.basis == full.basis and np.array_equal(got.shapes, full.shapes)
            assert np.array_equal(got.state.parameters, full.state.parameters)
            assert np.array_equal(got.state.controls, full.state.controls)
            assert got.steps == full.diagnostics.iterations > 0
    bent = np.array([(0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (3.0, 1.0), (4.0, 0.0)])
    line = np.column_stack([np.arange(5.0), np.zeros(5)])
    assert refit_family(bent, False, family, {"a": a}, None) is not None
    assert refit_family(line, False, family, {"a": a}, None) is None  # straight: fit's closed form
    assert refit_family(bent, False, "rational", {}, None) is None  # automatic weights: fit's retries
    assert refit_family(bent[:2], False, family, {"a": a}, None) is None
    with pytest.raises(solver.InvalidOptionError):
        refit_family(bent, False, family, {"a": 1.5}, None)  # checked as fit checks it
    # one step allowed: not converged after the fallbacks; fit's own curve, number for number
    for fallbacks in (True, False):
        slow = refit_family(pts, False, family, {"a": a}, None, max_iterations=1, fallbacks=fallbacks)
        ref = solver.fit(pts, family=family, a=a, measure=False, max_iterations=1, fallbacks=fallbacks)
        assert isinstance(slow, solver.Curve) and not slow.diagnostics.converged
        assert slow.diagnostics.status == ref.diagnostics.status
        assert slow.diagnostics.iterations == ref.diagnostics.iterations
        assert np.array_equal(slow.controls, ref.controls) and slow.diagnostics.notes == ref.diagnostics.notes


def _same_fields(a: object, b: object, where: str = "") -> None:
    """Every field of two (nested) dataclasses equal: arrays element for element, floats exactly."""
    import dataclasses

    for f in dataclasses.fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        name = f"{where}{f.name}"
        if dataclasses.is_dataclass(x):
            _same_fields(x, y, name + ".")
        elif isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y), name
        else:
            assert type(x) is type(y) and x == y, name


def test_compiled_settle_is_the_general_assembly_field_for_field():
    """settle_refit's compiled κ path (_settle_kappa) makes the Curve _assemble makes, value for value."""
    from solver import fitting

    rng = np.random.default_rng(31)
    cases = 0
    for closed, n in ((True, 3), (True, 12), (False, 3), (False, 9), (True, 40), (False, 25)):
        for _ in range(4):
            t = np.linspace(0, 2 * np.pi if closed else 2.5, n, endpoint=not closed)
            scale, shift = 10.0 ** rng.uniform(-2, 3), rng.uniform(-1e3, 1e3, 2)
            pts = scale * (np.column_stack([np.cos(t), 0.7 * np.sin(2 * t)]) + rng.normal(0, 0.05, (n, 2))) + shift
            got = fitting.refit_kappa(pts, closed, None)
            if got is None:
                continue
            state = got[1]
            fast = fitting._settle_kappa(np.ascontiguousarray(pts), closed, state, fitting._REFIT_OPTIONS)
            assert fast is not None
            original = fitting._settle_kappa
            try:
                fitting._settle_kappa = lambda *a: None  # type: ignore[assignment]
                general = fitting.settle_refit(pts, closed, state)
            finally:
                fitting._settle_kappa = original
            assert fitting.settle_refit(pts, closed, state).controls is not general.controls
            _same_fields(fast, general)
            cases += 1
    assert cases >= 20
    # a state for other points, coincident neighbours, a line: the general path (fit) answers
    assert fitting._settle_kappa(np.ascontiguousarray(pts[[0, 0, 1, 2]]), False, state, fitting._REFIT_OPTIONS) is None


def test_settle_refit_assembles_the_refitted_curve_itself():
    """The Curve of a refit_kappa solution: its controls, fit's diagnostics, no re-solve."""
    from solver.fitting import refit_kappa, settle_refit

    rng = np.random.default_rng(8)
    for closed, n in ((True, 12), (False, 9), (True, 40)):
        t = np.linspace(0, 2 * np.pi if closed else 2.5, n, endpoint=not closed)
        pts = np.column_stack([60 * np.cos(t), 40 * np.sin(2 * t)]) + rng.normal(0, 1.0, (n, 2))
        got = refit_kappa(pts, closed, None)
        assert got is not None
        ctrl, state, _ = got
        curve = settle_refit(pts, closed, state)
        ref = solver.fit(pts, closed=closed, measure=False, state=state)  # fit's warm re-solve
        size = float(np.ptp(pts))
        # the measured curve itself (to the unit box's rounding), and fit's to its tolerance
        assert np.abs(curve.controls - ctrl).max() <= 1e-13 * size
        assert np.abs(curve.controls - ref.controls).max() <= 1e-8 * size
        d, r = curve.diagnostics, ref.diagnostics
        assert d.converged and d.status == r.status == "converged" and d.iterations == 0
        assert d.warm_start == "used" and d.straight is r.straight is False
        assert d.max_interpolation_error <= 1e-12 * size
        assert d.residuals["vertex"] <= 1e-7 and d.residuals["curvature"] <= 1e-7
        assert abs(d.max_g1_angle - r.max_g1_angle) <= 1e-9
        assert d.boundary_points == r.boundary_points and d.notes == r.notes
        assert np.array_equal(curve.segment_of_point, ref.segment_of_point)
        assert np.abs(curve.t_of_point - ref.t_of_point).max() <= 1e-8
        assert np.array_equal(curve.state.parameters, state.parameters)
    # what refit_kappa does not solve goes through fit: a state for other points is ignored
    other = settle_refit(pts[:-1], True, state)
    assert other.diagnostics.converged and len(other.controls) == len(pts) - 1
    # an εκ refit (trigonometric basis): its own segments, basis and shapes
    from solver.fitting import refit_family

    shaped = refit_family(pts, True, "epsilon-trig", {"a": 0.8}, None)
    assert shaped is not None
    curve = settle_refit(pts, True, shaped.state, "epsilon-trig", {"a": 0.8})
    ref = solver.fit(pts, closed=True, family="epsilon-trig", a=0.8, measure=False, state=shaped.state)
    size = float(np.ptp(pts))
    assert curve.family == "epsilon-trig" and curve.basis == shaped.basis == ref.basis
    assert np.abs(curve.controls - shaped.controls).max() <= 1e-13 * size
    assert np.abs(curve.controls - ref.controls).max() <= 1e-8 * size
    assert np.array_equal(curve.shapes, ref.shapes) and np.allclose(curve.shapes, 0.8)
    assert curve.diagnostics.converged and curve.diagnostics.residuals["vertex"] <= 1e-7


@pytest.mark.parametrize("closed", [True, False])
def test_kappa_sensitivity_is_the_derivative_of_the_solution_by_the_points(closed):
    """One factorisation at the solution gives what central differences of two refits give."""
    from solver.fitting import kappa_sensitivity, refit_kappa

    rng = np.random.default_rng(16)
    n = 11
    u = np.linspace(0, 2 * np.pi if closed else 2.4, n, endpoint=not closed)
    pts = np.column_stack([50 * np.cos(u), 35 * np.sin(u)]) + rng.normal(0, 1.5, (n, 2))
    base = solver.fit(pts, closed=closed)
    t = base.state.parameters
    assert ((t <= 0) | (t >= 1)).any() and ((t > 0) & (t < 1)).any()  # boundary points, and inner ones
    inner = np.arange(n) if closed else np.arange(1, n - 1)
    which = np.repeat(inner, 2)
    angle = rng.uniform(0, 2 * np.pi, len(which))
    dirs = np.column_stack([np.cos(angle), np.sin(angle)])
    got = kappa_sensitivity(pts, closed, base.state, which, dirs)
    assert got is not None
    dc, dl, dt = got
    h = 1e-4
    for j, (k, v) in enumerate(zip(which, dirs, strict=True)):
        moved = []
        for sign in (1.0, -1.0):
            p = pts.copy()
            p[k] += sign * h * v
            refit = refit_kappa(p, closed, base.state)
            assert refit is not None
            moved.append(refit[1])
        fd_c = (moved[0].controls - moved[1].controls) / (2 * h)
        fd_l = (moved[0].ratios - moved[1].ratios) / (2 * h)
        fd_t = (moved[0].parameters - moved[1].parameters) / (2 * h)
        assert np.abs(fd_c - dc[j]).max() <= 1e-5 * (1 + np.abs(fd_c).max()), j
        assert np.abs(fd_l - dl[j]).max() <= 1e-5 * (1 + np.abs(fd_l).max()), j
        assert np.abs(fd_t - dt[j]).max() <= 1e-5 * (1 + np.abs(fd_t).max()), j
        assert not dt[j][(t <= 0) | (t >= 1)].any()  # the points at a bound stay there
    # an open curve's ends are not unknowns' points: declined
    if not closed:
        assert kappa_sensitivity(pts, closed, base.state, np.array([0]), np.array([[1.0, 0.0]])) is None


@pytest.mark.parametrize(
    ("closed", "n", "lobes", "before"),
    [(True, 300, 3, 4113), (False, 200, 5, 4136)],
)
def test_dense_samplings_near_boundary_solutions_converge_after_a_failed_newton_step(closed, n, lobes, before):
    # dense samplings of smooth curves put about half their points at a bound of t; a Newton
    # attempt that got within 1e-2 and then changed its active set found no decrease and was
    # undone (local_global.RETRY_BELOW): these took ``before`` iterations (now ~1,050), half
    # of them plain steps after such a failure
    if closed:
        u = np.linspace(0, 2 * np.pi, n, endpoint=False)
        r = 100 + 20 * np.sin(lobes * u) + 5 * np.sin(7 * u)
        pts = np.column_stack([r * np.cos(u), r * np.sin(u)])
    else:
        u = np.linspace(0, 3, n)
        pts = np.column_stack([100 * u, 20 * np.sin(lobes * u)])
    curve = solver.fit(pts, closed=closed)
    d = curve.diagnostics
    assert d.converged, d.status
    assert d.iterations <= before // 3, d.iterations
    assert len(d.boundary_points) >= n // 4
    # sliver segments next to the boundary points limit the vertex and |κ| residuals and the
    # peaks' placement (the curve of the old schedule: 3e-10–7e-8 and 3e-6–1.1e-4; README,
    # Known limitations)
    assert_kappa_properties(curve, pts, vertex_tol=2e-7, g2_tol=1e-4, peak_tol=1e-8)


def test_line_curve_is_fit_of_two_points_number_for_number():
    """The raster loop's corner-to-corner lines skip fit's generic stages; the curve is the same."""
    from dataclasses import asdict

    from solver.fitting import line_curve

    rng = np.random.default_rng(7)
    for k in range(500):
        scale = 10.0 ** rng.uniform(-6, 6)
        pts = rng.normal(size=(2, 2)) * scale + rng.normal(size=2) * scale * rng.choice([0.0, 1.0, 1e3])
        if k % 5 == 0:
            pts[1] = pts[0] + [scale, 0.0]  # axis-aligned
        a, b = solver.fit(pts, closed=False, measure=False), line_curve(pts)
        assert a.controls.tobytes() == b.controls.tobytes() and a.kinds == b.kinds == ("line",)
        assert asdict(a.diagnostics) == asdict(b.diagnostics)
        assert np.array_equal(a.segment_of_point, b.segment_of_point) and np.array_equal(a.t_of_point, b.t_of_point)
        assert a.segment_of_point.dtype == b.segment_of_point.dtype
        assert a.state is None and b.state is None and (a.family, a.closed, a.basis) == (b.family, b.closed, b.basis)
    with pytest.raises(solver.DegenerateCurveError):
        line_curve(np.array([[1.0, 2.0], [1.0, 2.0]]))


#: A closed 33-point centreline of syn_wobbly_loop (a fit round at session 41's edge level;
#: full precision: 1e-3 px moves it off the trap). The plain iteration crawls to a fixed
#: point that is no solution: point 3's join lands on it (t = 1 − 3e-8, its segment's vertex
#: at 0.15), and every Newton attempt from there fails.
JOIN_ON_POINT = [
    [215.95626009219927, 70.91090596504786],
    [236.8727546341867, 78.9760496686524],
    [259.1906228360746, 106.10390379601567],
    [271.3368218060559, 124.89614511982053],
    [277.6372455054155, 137.31772501259172],
    [280.9482592724753, 146.74053188769392],
    [290.64565517155626, 162.00146507683394],
    [306.0312211176764, 170.0897717062633],
    [327.12278739648474, 179.19474175395072],
    [348.01915905926023, 196.47821274928594],
    [352.9903252119843, 214.19999879689513],
    [343.9540086644628, 240.1138161076909],
    [320.8222043605315, 269.67294704118336],
    [284.74722610477966, 282.436093647179],
    [255.64565894150175, 290.15468084471473],
    [225.50188018821362, 298.89036260020634],
    [184.41143275359826, 290.80480915726685],
    [166.18768505180608, 294.90339343533213],
    [149.43152505095793, 299.8163111769235],
    [84.10122058857792, 287.5552349335098],
    [57.88135819202363, 260.52037639256093],
    [68.36927016321398, 226.5438237306027],
    [71.52849909232961, 223.32507115006305],
    [78.19425040826471, 215.22276900146213],
    [87.50782506497298, 204.7831818382821],
    [87.76555675406144, 204.34608190645986],
    [94.95803572339284, 188.24091985763326],
    [98.15457298594818, 166.71074609263135],
    [105.90788268505176, 145.23581637205558],
    [109.32115083203723, 131.3205099063087],
    [119.7104204221995, 106.47848937390204],
    [170.93725446734132, 83.57642676820258],
    [189.2456679971394, 75.6044719978623],
]  # fmt: skip


def test_a_join_landed_on_its_point_is_restarted_and_the_solve_converges():
    """Before local_global.KICKS the solve stopped at that fixed point after 2,479 steps,
    unconverged (the vertex residual 0.85; the raster fit's compiled loop handed the path
    back): now point 3 is started afresh once the plain steps crawl there, and the solve
    converges to a κ-curve with every point a |κ| maximum or a true boundary point."""
    curve = solver.fit(JOIN_ON_POINT, closed=True)
    d = curve.diagnostics
    assert_kappa_properties(curve, JOIN_ON_POINT, g2_tol=1e-8)
    assert d.residuals["vertex"] <= 1e-10 and d.iterations < 1_000
    for r in d.points:
        assert r.local_max or r.boundary, r


def test_restart_misses_starts_afresh_only_the_points_whose_join_landed_on_them():
    """JOIN_ON_POINT after 300 steps of its solve: point 3 sits 3e-8 from t = 1, more than
    KICK_MISS from its vertex. restart_misses gives it, and the two ratios beside it, a cold
    start's unknowns and leaves every other unknown as it was; with a tighter ``near`` than
    its distance to the bound it touches nothing."""
    from solver import local_global as lg

    pts = np.asarray(JOIN_ON_POINT)
    m = (pts - pts.min(0)) / np.ptp(pts, axis=0).max()
    n = len(m)
    ones = np.ones(n)
    c, lam, t = m.copy(), np.full(n, 0.5), np.full(n, 0.5)
    status = lg.solve(lg.KAPPA, 0, ones, ones, m, True, c, lam, t, 3, 0.05, 30, 8, True, 1e-12, 1e-10, 300, 0.0)[0]
    assert status == lg.MAX_ITERATIONS and 1e-9 < 1.0 - t[3] < 1e-6
    before = (c.copy(), lam.copy(), t.copy())
    assert lg.restart_misses(lg.KAPPA, 0, ones, ones, m, True, c, lam, t, 1e-9) == 0
    assert lg.restart_misses(lg.KAPPA, 0, ones, ones, m, True, c, lam, t, 1e-6) == 1
    assert np.array_equal(c[3], m[3]) and t[3] == 0.5 and lam[2] == lam[3] == 0.5
    others = np.arange(n) != 3
    assert np.array_equal(c[others], before[0][others]) and np.array_equal(t[others], before[2][others])
    assert np.array_equal(np.delete(lam, [2, 3]), np.delete(before[1], [2, 3]))


def test_thousands_of_wavy_closed_and_open_curves_all_converge():
    """3,000 seeded wavy curves (6–40 points, 2–7 lobes, evenly or randomly spaced, noise up
    to 3% of the size; two in three closed): every κ solve converges. Before the kicks
    (local_global.KICKS) two of them stopped at a fixed point that was no solution (1,927
    steps between them); at 40–150 points 2 of 500 more now converge (docs/history.md,
    session 42)."""
    rng = np.random.default_rng(13)
    failed = []
    for i in range(3000):
        n = int(rng.integers(6, 40))
        closed = bool(rng.integers(0, 3) > 0)
        lobes, amp, noise = int(rng.integers(2, 8)), rng.uniform(0.05, 0.4), rng.choice([0.0, 0.002, 0.01, 0.03])
        u = np.sort(rng.uniform(0, 1, n)) if rng.random() < 0.5 else np.linspace(0, 1, n, endpoint=not closed)
        a = 2 * np.pi * u
        r = 1 + amp * np.sin(lobes * a + rng.uniform(0, 6)) + amp * 0.5 * np.sin((lobes + 3) * a)
        pts = np.c_[r * np.cos(a), r * np.sin(a)] * 150 + rng.normal(0, noise * 150, (n, 2))
        d = solver.fit(pts, closed=closed).diagnostics
        if not d.converged:
            failed.append((i, d.status, d.iterations))
    assert failed == []
