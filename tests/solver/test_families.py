"""The κ family beyond κ: εκ (cubic, trigonometric) and rational curves, measured on the output."""

import json
from dataclasses import replace

import numpy as np
import pytest

import solver
from solver import bases, generic, hermite
from solver.errors import InvalidOptionError
from solver.export.cubic import to_cubics
from solver.export.svg import elliptical_arc
from solver.hermite import _point_frames, _span_residual, span_pieces
from solver.points import Frame
from solver.segments import SegmentSet
from tests.conftest import SHARED

SHAPE = [(0, 0), (1, 0.2), (2, 1.5), (1.2, 2.2), (0.1, 1.8), (-0.5, 1.0)]
U = np.linspace(0.0, 6.0, 601)


def assert_family_properties(curve, points, g2_tol=1e-9):
    """Interpolation, |κ| maxima only at the input points, G1 everywhere, G2 except at inflections."""
    d = curve.diagnostics
    assert d.converged, (d.status, d.notes)
    pts = np.asarray(points, float)
    diag = np.hypot(*np.ptp(pts, axis=0))
    assert d.max_interpolation_error <= 1e-9 * diag
    assert d.off_point_peaks == []
    assert d.max_g1_angle <= 1e-9
    assert d.max_curvature_mismatch <= g2_tol
    for j in d.joins:
        if not j.inflection:
            assert np.sign(j.curvature_before) == np.sign(j.curvature_after)


@pytest.mark.parametrize("closed", [True, False])
def test_identities_reproduce_kappa(closed):
    kappa = solver.fit(SHAPE, closed)
    for family, opts in [("epsilon", {"a": 2 / 3}), ("epsilon", {}), ("rational", {"weights": "unit"}),
                         ("rational", {"weights": [1.0] * len(SHAPE)})]:  # fmt: skip
        other = solver.fit(SHAPE, closed, family, **opts)
        m = len(kappa.controls)
        u = np.linspace(0.0, m, 50 * m + 1)
        assert np.max(np.abs(other.evaluate(u) - kappa.evaluate(u))) <= 1e-12, (family, opts)


@pytest.mark.parametrize(("family", "a"), [("epsilon", 0.75), ("epsilon", 0.95), ("epsilon-trig", 0.75),
                                           ("epsilon-trig", 0.9)])  # fmt: skip
@pytest.mark.parametrize("closed", [True, False])
def test_epsilon_families_keep_the_kappa_properties(family, a, closed):
    curve = solver.fit(SHAPE, closed, family, a=a)
    assert_family_properties(curve, SHAPE)


def test_larger_a_raises_curvature_at_its_point():
    base = solver.fit(SHAPE, True, "epsilon")
    for family, lo in [("epsilon", 2 / 3), ("epsilon-trig", 0.6)]:
        low = solver.fit(SHAPE, True, family, a=lo)
        for i in range(len(SHAPE)):
            a = [lo] * len(SHAPE)
            a[i] = 0.95
            sharp = solver.fit(SHAPE, True, family, a=a)
            assert sharp.diagnostics.converged
            k_low = abs(low.diagnostics.points[i].curvature)
            k_high = abs(sharp.diagnostics.points[i].curvature)
            assert k_high > 1.2 * k_low, (family, i)
    assert base.diagnostics.converged


def test_trig_vertex_condition_matches_sampled_curvature():
    """The t_i condition (with the |r′|² factor the public code drops) is the sampled peak."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        q0, c, q2 = rng.uniform(-1, 1, (3, 2))
        a = rng.uniform(0.5, 0.95)
        t = np.linspace(0.0, 1.0, 20001)
        ss = solver.segments.SegmentSet(np.array([[q0, c, q2]]), bases.TRIG, np.array([a]))
        k = np.abs(ss.curvature(np.zeros(len(t), dtype=np.int64), t))
        i = int(np.argmax(k))
        if i in (0, len(t) - 1):
            continue
        res, jac, jt = np.empty(3), np.empty((3, 9)), np.empty(3)
        # h at the sampled peak is ~0 and changes sign there, from − to +
        h = []
        for tt in (t[i - 1], t[i + 1]):
            generic.point_rows(bases.TRIG, a, q0, c, q2, 0.0, 1.0, tt, q0, res, jac, jt)
            h.append(res[2])
        assert h[0] < 0.0 < h[1]


def test_circle_is_reproduced_by_rational_weights():
    rng = np.random.default_rng(3)
    for rule in ("clamped", "min-eccentricity", "half-angle"):
        for n in (5, 7, 9):
            gaps = rng.uniform(0.5, 1.5, n)
            ang = np.cumsum(gaps) / gaps.sum() * 2 * np.pi
            if np.max(np.diff(np.concatenate([ang, [ang[0] + 2 * np.pi]]))) > 2 * np.pi / 3:
                continue
            pts = np.column_stack([3 + 2 * np.cos(ang), -1 + 2 * np.sin(ang)])
            curve = solver.fit(pts, True, "rational", weights=rule)
            assert curve.diagnostics.converged, (rule, n)
            assert curve.diagnostics.tension_scale == 1.0  # the rule's own weights
            m = len(curve.controls)
            on = curve.evaluate(np.linspace(0, m, 200 * m + 1))
            radial = np.hypot(on[:, 0] - 3, on[:, 1] + 1) - 2
            assert np.max(np.abs(radial)) <= 1e-9 * 2, (rule, n, np.max(np.abs(radial)))
            # constant |κ|: every point is a (weak) maximum, and rounding makes no peaks
            assert curve.diagnostics.off_point_peaks == []
            assert all(p.local_max for p in curve.diagnostics.points)


def test_rational_weights_change_sharpness_and_keep_properties():
    soft = solver.fit(SHAPE, True, "rational", weights=[0.8] * 6)
    hard = solver.fit(SHAPE, True, "rational", weights=[2.0] * 6)
    for c in (hard,):
        assert_family_properties(c, SHAPE)
    assert soft.diagnostics.converged or soft.diagnostics.status == "curvature-minimum"
    k_hard = max(abs(p.curvature) for p in hard.diagnostics.points)
    k_unit = max(abs(p.curvature) for p in solver.fit(SHAPE, True).diagnostics.points)
    assert k_hard > k_unit


def test_elliptical_arc_is_the_rational_segment():
    """SVG arc parameters (F.6.5 of the SVG spec) trace the same conic as the segment."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        q0, c, q2 = rng.uniform(-1, 1, (3, 2))
        w = rng.uniform(0.1, 0.95)
        rx, ry, rot, large, sweep = elliptical_arc(q0, c, q2, w)
        ss = solver.segments.SegmentSet(np.array([[q0, c, q2]]), bases.RATIONAL, np.array([w]))
        pts = ss.evaluate(np.zeros(11, dtype=np.int64), np.linspace(0, 1, 11))
        phi = np.radians(rot)
        rot_m = np.array([[np.cos(phi), np.sin(phi)], [-np.sin(phi), np.cos(phi)]])
        # the centre is the same as in elliptical_arc; points satisfy the ellipse equation
        mid = 0.5 * (q0 + q2)
        centre = (mid - w * w * c) / (1 - w * w)
        local = (pts - centre) @ rot_m.T
        assert np.allclose((local[:, 0] / rx) ** 2 + (local[:, 1] / ry) ** 2, 1.0, atol=1e-9)
        assert large == 0


def test_cubic_output_is_exact_for_polynomials_and_bounded_otherwise():
    for family, opts in [("kappa", {}), ("epsilon", {"a": 0.8}), ("epsilon-trig", {"a": 0.7}),
                         ("rational", {"weights": [1.7] * 6})]:  # fmt: skip
        curve = solver.fit(SHAPE, True, family, **opts)
        pieces, err = to_cubics(curve)
        size = float(np.max(np.ptp(curve.controls.reshape(-1, 2), axis=0)))
        if family in ("kappa", "epsilon"):
            assert err == 0.0
        assert err <= 1e-6 * size
        body = curve.to_json("cubic")
        assert all(s["type"] == "cubic" for s in body["segments"])
        assert " Q " not in body["svg"]["path"] and " A " not in body["svg"]["path"]
        for i, cubics in enumerate(pieces):
            assert np.allclose(cubics[0][0], curve.controls[i, 0])
            assert np.allclose(cubics[-1][-1], curve.controls[i, -1])


def _dense_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance from a sample of ``a`` to the polyline through the samples of ``b``."""
    q0, q1 = b[:-1], b[1:]
    e = q1 - q0
    rel = a[:, None, :] - q0[None, :, :]
    t = np.clip((rel * e).sum(-1) / np.maximum((e * e).sum(-1), 1e-300), 0.0, 1.0)
    return float(np.sqrt(((rel - t[..., None] * e) ** 2).sum(-1).min(axis=1)).max())


def test_cubics_of_trigonometric_segments_are_within_their_reported_error_and_fewer(monkeypatch):
    """The cubics' tangent lengths come from least squares, with the samples' cubic
    parameters moved to their nearest points (export.cubic._hermite_fit): on this trig curve
    at a tolerance of 1e-4 of its size they need fewer cubics than the plain Hermite
    interpolants (11 against 21; at the default 1e-6, 40 against 78), and a dense check of
    each segment against its cubics, both ways, stays within the reported error (plus the
    dense polylines' own chord error)."""
    from solver.export import cubic

    curve = solver.fit(SHAPE, True, "epsilon-trig", a=0.6)
    size = float(np.max(np.ptp(curve.controls.reshape(-1, 2), axis=0)))
    tol = 1e-4 * size
    pieces, err = to_cubics(curve, tol)
    assert 0.0 < err <= tol
    u = np.linspace(0.0, 1.0, 600)
    for i, cubics in enumerate(pieces):
        true = curve.evaluate(i + u * 0.999999)
        approx = np.vstack([cubic._cubic_points(cb, u) for cb in cubics])
        assert max(_dense_distance(true, approx), _dense_distance(approx, true)) <= err + 0.05 * tol
        assert np.allclose(cubics[0][0], curve.controls[i, 0]) and np.allclose(cubics[-1][-1], curve.controls[i, -1])

    def interpolant(p0, v0, p1, v1, true, uu):
        plain = np.array([p0, p0 + v0, p1 - v1, p1])
        return plain, float(np.max(np.hypot(*(true - cubic._cubic_points(plain, uu)).T)))

    monkeypatch.setattr(cubic, "_hermite_fit", interpolant)
    plain_pieces, plain_err = to_cubics(curve, tol)
    assert plain_err <= tol
    assert sum(map(len, pieces)) < sum(map(len, plain_pieces))


def test_per_point_options_are_checked():
    with pytest.raises(InvalidOptionError) as info:
        solver.fit(SHAPE, True, "epsilon", a=[0.7] * 5)
    assert info.value.field == "options.a"
    with pytest.raises(InvalidOptionError) as info:
        solver.fit(SHAPE, True, "epsilon", a=[0.7, 0.7, 1.0, 0.7, 0.7, 0.7])
    assert info.value.field == "options.a[2]"
    with pytest.raises(InvalidOptionError) as info:
        solver.fit(SHAPE, True, "epsilon-trig", a=0.4)
    assert info.value.field == "options.a"
    with pytest.raises(InvalidOptionError, match="does not apply"):
        solver.fit(SHAPE, True, "kappa", a=0.7)
    with pytest.raises(InvalidOptionError, match="clamped"):
        solver.fit(SHAPE, True, "rational", weights="unit", tension=2.0)
    with pytest.raises(InvalidOptionError) as info:
        solver.fit(SHAPE, True, "rational", weights=[1, 1, -1, 1, 1, 1])
    assert info.value.field == "options.weights[2]"


def _per_point_a_files():
    for name in ("zwfz-multi-epsilon-ClosedEkcurveKTM1.json", "zwfz-multi-epsilon-OpenEkcurveKTM2.json",
                 "zwfz-multi-epsilon-bearpts.json", "zwfz-multi-epsilon-birdpts.json"):  # fmt: skip
        for curve in json.loads((SHARED / "reference-shapes" / name).read_text())["curves"]:
            if "a" in curve and len(curve["points"]) >= 3:
                yield name, curve


def test_reference_shapes_with_per_point_a():
    count = 0
    for _name, ref in _per_point_a_files():
        a = np.clip(np.asarray(ref["a"], float), 2 / 3, 0.999)
        curve = solver.fit(ref["points"], ref["closed"], "epsilon", a=a.tolist())
        assert_family_properties(curve, ref["points"], g2_tol=1e-7)
        count += 1
    assert count > 0


@pytest.mark.parametrize("family", ["kappa", "epsilon", "epsilon-trig", "rational"])
@pytest.mark.parametrize("closed", [True, False])
def test_corners_restart_the_curve(family, closed):
    opts = {"rational": {"weights": [1.5] * 6}}.get(family, {})
    flags = [False, False, True, False, False, False]
    curve = solver.fit(SHAPE, closed, family, corners=flags, **opts)
    d = curve.diagnostics
    assert d.converged and d.corners == [2]
    assert d.max_interpolation_error <= 1e-12
    corner = [j for j in d.joins if j.corner]
    assert len(corner) == 1
    # G0 at the corner, and the corner is the input point itself
    assert np.allclose(corner[0].location, SHAPE[2], atol=1e-12)
    m = len(curve.controls)
    left = curve.evaluate(np.array([corner[0].index + 1 - 1e-12]))
    right = curve.evaluate(np.array([(corner[0].index + 1) % m]))
    assert np.allclose(left, right, atol=1e-9)
    # the tangent is free to turn there (G0 only), and smooth everywhere else
    assert corner[0].g1_angle > 1e-3
    assert d.max_g1_angle <= 1e-9 and d.max_curvature_mismatch <= 1e-9
    assert d.off_point_peaks == []


def test_corner_flags_are_checked():
    with pytest.raises(InvalidOptionError) as info:
        solver.fit(SHAPE, True, corners=[True, False])
    assert info.value.field == "options.corners"
    with pytest.raises(InvalidOptionError) as info:
        solver.fit(SHAPE, True, corners=[False, 1, False, False, False, False])
    assert info.value.field == "options.corners[1]"
    plain = solver.fit(SHAPE, False, corners=[True, False, False, False, False, True])
    assert plain.diagnostics.corners == [] and len(plain.controls) == 4


def _project(curve, q, u0):
    """Parameter of the point of ``curve`` nearest to q, by Newton from u0 (for exact comparisons)."""
    m = len(curve.controls)
    u = u0
    for _ in range(30):
        seg = min(int(u), m - 1)
        t = u - seg
        p, d1, d2, _ = curve.segment_set.derivatives(np.array([seg]), np.array([t]))
        r = p[0] - q
        g = r @ d1[0]
        h = d1[0] @ d1[0] + r @ d2[0]
        u = min(max(u - g / h, 0.0), float(m))
    return u


def _distance_to(curve, other, samples=40):
    """Largest distance from points sampled on ``other`` to ``curve`` (projection, not sampling)."""
    dense = np.linspace(0.0, len(curve.controls), 4001)
    ref = curve.evaluate(dense)
    worst = 0.0
    for q in other.evaluate(np.linspace(0.0, len(other.controls), samples * len(other.controls) + 1)):
        u = _project(curve, q, dense[int(np.argmin(np.hypot(*(ref - q).T)))])
        worst = max(worst, float(np.hypot(*(curve.evaluate(np.array([u]))[0] - q))))
    return worst


def _unit(angle):
    return np.array([np.cos(angle), np.sin(angle)])


@pytest.mark.parametrize("closed", [True, False])
def test_hermite_without_overrides_is_the_kappa_curve(closed):
    kappa = solver.fit(SHAPE, closed)
    curve = solver.fit(SHAPE, closed, "hermite")
    assert curve.diagnostics.converged
    assert set(curve.kinds) == {"cubic"}
    assert _distance_to(kappa, curve) <= 1e-12
    assert _distance_to(curve, kappa) <= 1e-12


@pytest.mark.parametrize("closed", [True, False])
def test_hermite_honours_tangent_and_curvature_overrides(closed):
    kappa = solver.fit(SHAPE, closed)
    base = solver.fit(SHAPE, closed, "hermite")
    p = base.diagnostics.points[2]
    d = base.segment_set.tangent(np.array([p.segment]), np.array([p.t]))[0]
    angle = float(np.arctan2(d[1], d[0])) + 0.03
    tangents = [None, None, angle, None, None, None]
    curve = solver.fit(SHAPE, closed, "hermite", tangents=tangents)
    dg = curve.diagnostics
    assert dg.converged, dg.notes
    q = dg.points[2]
    got = curve.segment_set.tangent(np.array([q.segment]), np.array([q.t]))[0]
    assert np.allclose(got / np.hypot(*got), _unit(angle), atol=1e-12)
    assert q.curvature == pytest.approx(kappa.diagnostics.points[2].curvature, rel=1e-9)
    assert (
        dg.max_interpolation_error <= 1e-12 and dg.max_g1_angle <= 1e-9 and dg.max_curvature_mismatch <= 1e-9
    )
    assert dg.off_point_peaks == []
    # a sharper point (one the construction can reach: §7.6 limits the region, see below)
    k = 3 if closed else 2
    target = 1.1 * abs(kappa.diagnostics.points[k].curvature)
    curvatures = [None] * 6
    curvatures[k] = target
    sharper = solver.fit(SHAPE, closed, "hermite", curvatures=curvatures)
    assert sharper.diagnostics.converged, sharper.diagnostics.notes
    assert abs(sharper.diagnostics.points[k].curvature) == pytest.approx(target, rel=1e-9)
    assert sharper.diagnostics.max_curvature_mismatch <= 1e-9
    assert sharper.diagnostics.off_point_peaks == []
    # locality: the pieces of spans that do not touch point k are the κ-curve's
    seg = [r.segment for r in sharper.diagnostics.points]
    touched = set(range(seg[k - 1], seg[k + 1]))
    for i in sorted(set(range(len(sharper.controls))) - touched):
        piece = replace(sharper, controls=sharper.controls[i : i + 1], kinds=("cubic",), closed=False)
        assert _distance_to(kappa, piece) <= 1e-12, i


def test_hermite_next_to_a_collapsed_segment_has_its_tangent():
    # integer-grid input whose κ-curve collapses point 6's segment to the point (a boundary
    # solution): its tangent was 0/0, and an override next to it raised scipy's
    # "Residuals are not finite" (a 500 through the API)
    pts = [[-1, -3], [-1, 2], [0, -1], [-3, -2], [-5, 0], [1, 1], [-1, 4], [1, 1], [-4, -1], [-2, 3], [-1, -1],
           [-1, 4], [-2, -3], [0, 0], [4, 3], [1, -1], [0, 4], [1, 2]]  # fmt: skip
    kappa = solver.fit(pts, True)
    seg, t = kappa.segment_of_point, kappa.t_of_point
    assert np.all(kappa.controls[seg[6]] == kappa.controls[seg[6]][0])  # collapsed
    frame = Frame.of(np.asarray(pts, float))
    ss = SegmentSet(frame.to_unit(kappa.controls))
    tan, kap = _point_frames(ss, seg, t, True, frame.to_unit(np.asarray(pts, float)))
    assert np.all(np.isfinite(tan)) and np.all(np.isfinite(kap))
    assert np.allclose(np.hypot(tan[:, 0], tan[:, 1]), 1.0)
    # the collapsed point takes the tangent of the segment that meets it
    other = seg[6] - 1 if t[6] <= 0.5 else seg[6] + 1
    v = ss.tangent(np.array([other % len(ss)]), np.array([1.0 if t[6] <= 0.5 else 0.0]))[0]
    u = v / np.hypot(*v)
    assert abs(float(tan[6, 0] * u[1] - tan[6, 1] * u[0])) <= 1e-12 and float(tan[6] @ u) > 0.0
    d = ss.tangent(seg[7:8], t[7:8])[0]
    angles: list[float | None] = [None] * len(pts)
    angles[7] = float(np.arctan2(d[1], d[0]))
    curve = solver.fit(pts, True, "hermite", tangents=angles)
    assert np.all(np.isfinite(curve.controls))
    assert curve.diagnostics.max_interpolation_error <= 1e-9


def test_hermite_with_corners_and_a_straight_piece():
    # the straight middle piece's diagnostics had no "hermite" residual: a KeyError (a 500)
    pts = [(0, 0), (1, 2), (2, 0), (3, 0), (4, 0), (5, 2), (6, 0)]
    curve = solver.fit(pts, family="hermite", corners=[False, False, True, False, True, False, False])
    d = curve.diagnostics
    assert d.converged and d.corners == [2, 4]
    assert set(d.residuals) == {"interpolation", "vertex", "curvature", "hermite"}
    assert d.max_interpolation_error <= 1e-12
    straight = solver.fit([(0, 0), (1, 0), (2, 0)], family="hermite").diagnostics
    assert straight.straight and straight.residuals["hermite"] == 0.0


def test_hermite_reports_what_it_cannot_honour():
    base = solver.fit(SHAPE, False, "hermite")
    p = base.diagnostics.points[2]
    d = base.segment_set.tangent(np.array([p.segment]), np.array([p.t]))[0]
    curve = solver.fit(SHAPE, False, "hermite", tangents=[None, None, float(np.arctan2(d[1], d[0])) + 0.15, None,
                                                          None, None])  # fmt: skip
    dg = curve.diagnostics
    assert not dg.converged and dg.status == "unreachable"
    assert any("input points 1 and 2" in note for note in dg.notes)
    # declared with bounded work: the failed span's 13 starts of at most ROOT_EVALS evaluations
    # and one polish, and a little for the span 2-3 that solves (bounded trf, before, ran each
    # start of the failed span to its 300 evaluations: 3,900)
    failed = (1 + 3 * len(hermite.RESTARTS)) * hermite.ROOT_EVALS + hermite.POLISH_EVALS
    assert dg.iterations - base.diagnostics.iterations <= failed + 300
    with pytest.raises(InvalidOptionError) as info:
        solver.fit(SHAPE, False, "hermite", tangents=[0.0, None, None, None, None, None])
    assert info.value.field == "options.tangents[0]"
    with pytest.raises(InvalidOptionError) as info:
        solver.fit(SHAPE, True, "hermite", curvatures=[None, -1.0, None, None, None, None])
    assert info.value.field == "options.curvatures[1]"
    with pytest.raises(InvalidOptionError) as info:
        solver.fit(SHAPE, True, "hermite", tangents=[None] * 5)
    assert info.value.field == "options.tangents"


def test_hermite_span_residual_is_the_curvature_of_its_pieces():
    """The scalar span residual (the solvers' hot path) against the pieces it describes, their
    curvature measured by the segment evaluator: κ at P_i and at P_j as asked, |κ| continuous
    at the join, all times the chord; both hybrid branches (quadratic and restricted cubic) occur."""
    rng = np.random.default_rng(4)
    worst, cubic_branch = 0.0, 0
    for _ in range(400):
        p0, p1 = rng.normal(size=2), rng.normal(size=2)
        t0, t1 = (np.array([np.cos(a), np.sin(a)]) for a in rng.uniform(-np.pi, np.pi, 2))
        k0, k1 = rng.normal(size=2)
        chord = float(np.hypot(*(p1 - p0)))
        x = np.array([rng.uniform(0.05, 1.5), rng.uniform(0.05, 1.5), rng.uniform(0.05, 0.95)])
        left, right = span_pieces(p0, t0, p1, t1, x)
        ss = SegmentSet(np.array([left, right]))
        kl0, kl1 = ss.curvature(np.array([0, 0]), np.array([0.0, 1.0]))
        kr0, kr1 = ss.curvature(np.array([1, 1]), np.array([0.0, 1.0]))
        want = np.array([(kl0 - k0) * chord, (kr1 - k1) * chord, (abs(kl1) - abs(kr0)) * chord])
        got = _span_residual(x, p0, t0, float(k0), p1, t1, float(k1), chord)
        worst = max(worst, float(np.max(np.abs(got - want) / (1.0 + np.abs(want)))))
        quadratic = np.allclose(left[1], left[0] + 2.0 / 3.0 * (p0 + x[0] * t0 - left[0]))
        cubic_branch += not quadratic
    assert worst <= 1e-9
    assert 0 < cubic_branch < 400


def test_hermite_with_a_corner():
    curve = solver.fit(SHAPE, True, "hermite", corners=[False, False, True, False, False, False])
    d = curve.diagnostics
    assert d.converged and d.corners == [2]
    assert d.max_interpolation_error <= 1e-12 and d.max_curvature_mismatch <= 1e-9


def test_svg_reports_its_approximation_error():
    exact = solver.fit(SHAPE, True, "rational", weights=[0.9] * 6).to_json()
    assert " A " in exact["svg"]["path"] and exact["svg"]["max_error"] == 0.0
    trig = solver.fit(SHAPE, True, "epsilon-trig").to_json()
    size = float(np.ptp(np.asarray(SHAPE), axis=0).max())
    assert 0.0 < trig["svg"]["max_error"] <= 1e-6 * size * 1.5
    assert solver.fit(SHAPE, True).to_json()["svg"]["max_error"] == 0.0


def _reference_curves():
    for path in sorted((SHARED / "reference-shapes").glob("*.json")):
        yield from json.loads(path.read_text())["curves"]


@pytest.mark.parametrize(
    ("family", "opts", "must_converge", "off_allowed"),
    [("epsilon", {"a": 0.9}, 1.0, 0), ("epsilon-trig", {}, 1.0, 1), ("rational", {"weights": 1.5}, 1.0, 0),
     ("hermite", {}, 1.0, 0), ("rational", {}, 1.0, 0), ("rational", {"weights": "min-eccentricity"}, 1.0, 0)],
)  # fmt: skip
def test_every_reference_shape_in_every_family(family, opts, must_converge, off_allowed):
    """All published point sets: properties on every converged curve; the measured share that
    converges and off-point maxima are bounded (the trigonometric basis at its default a can
    peak at a join; automatic rational weights raise their tension where the rule's own
    weights cannot put the maxima at the points, see test_tension_is_raised_only_where_needed)."""
    seen = converged = off = 0
    for ref in _reference_curves():
        n = len(ref["points"])
        kw = {k: [v] * n if isinstance(v, float) and k == "weights" else v for k, v in opts.items()}
        curve = solver.fit(ref["points"], ref["closed"], family, **kw)
        d = curve.diagnostics
        seen += 1
        if not d.converged:
            assert d.status in ("max-iterations", "curvature-minimum"), d.status
            continue
        converged += 1
        size = float(np.ptp(np.asarray(ref["points"], float), axis=0).max())
        assert d.max_interpolation_error <= 1e-9 * size
        assert d.max_g1_angle <= 1e-9 and d.max_curvature_mismatch <= 1e-6
        off += bool(d.off_point_peaks)
    assert seen >= 90
    assert converged >= must_converge * seen, (converged, seen)
    assert off <= off_allowed


def test_tension_is_raised_only_where_needed():
    """A spiky star whose clamped weights (μ = 1) give no curve with its |κ| maxima at the
    points: the fit raises the tension by one reported factor, and the returned weights are
    exactly the rule's with that tension, measured on the returned segments."""
    from solver import rational
    from tests.solver.test_family_properties import _sample

    rng = np.random.default_rng(2026)
    stars = [_sample(rng, True) for _ in range(16)]
    raised = [solver.fit(p, True, "rational") for p in stars]
    scales = [c.diagnostics.tension_scale for c in raised]
    assert scales[0] == 1.0 and scales[15] > 1.0, scales  # measured: star 15 needs 1.1
    for curve, scale in zip(raised, scales, strict=True):
        d = curve.diagnostics
        assert d.converged and d.off_point_peaks == []
        assert d.max_g1_angle <= 1e-9 and d.max_curvature_mismatch <= 1e-6
        assert (scale > 1.0) == any("tension was raised" in note for note in d.notes)
        for (q0, c, q2), w in zip(curve.controls, curve.shapes, strict=True):
            rule = rational.weight(rational.CLAMPED, scale, *(q0 - c), *(q2 - c))[0]
            assert abs(w - rule) <= 1e-9 * w
    # the same star at the raised tension, asked for: the same curve, nothing raised
    asked = solver.fit(stars[15], True, "rational", tension=scales[15])
    assert asked.diagnostics.tension_scale == 1.0
    assert np.max(np.abs(asked.controls - raised[15].controls)) <= 1e-9
    # without measuring (the raster fit's refits) the peaks are still found, so the same
    # stars get the same tension and the same curves; joins and point reports stay empty
    for star, curve in zip(stars, raised, strict=True):
        quick = solver.fit(star, True, "rational", measure=False)
        assert quick.diagnostics.tension_scale == curve.diagnostics.tension_scale
        assert np.array_equal(quick.controls, curve.controls)
        if curve.diagnostics.tension_scale == 1.0:
            assert quick.diagnostics.points == [] and quick.diagnostics.joins == []
            assert quick.diagnostics.peaks == curve.diagnostics.peaks


#: A random wavy closed curve (4 decimals) whose clamped weights at μ = 1 give no Newton
#: solution in 5,000 steps; at μ = 1.1 Newton converges in ~70.
NO_NEWTON_AT_OWN_TENSION = [
    [0.6365, 0.3154], [-0.118, 1.2544], [-0.5969, 1.2707], [-1.0172, 1.0969], [-1.2667, 0.384],
    [-1.2211, 0.2365], [-0.9742, -0.1338], [0.0575, -0.9109], [0.3618, -0.8713], [0.7019, -0.1405],
]  # fmt: skip


@pytest.fixture
def fallback_calls(monkeypatch) -> list[int]:
    """Calls of the dense least-squares fallback (solver.fitting._least_squares_fallback)."""
    import solver.fitting as fitting

    real = fitting._least_squares_fallback
    calls: list[int] = []

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(fitting, "_least_squares_fallback", counted)
    return calls


def test_raised_tension_by_newton_comes_before_the_least_squares_fallbacks(fallback_calls):
    """Automatic weights whose own Newton solve fails try the raised tensions by Newton before
    the dense least-squares fallback (seconds on 30-40 points; it rescued μ = 1 on 1 of 15 such
    corpus fits): here 1.1 converges at once and the fallback never runs. On this input the
    fallback would have found a μ = 1 curve (the order before session 14 returned that one):
    the price of the order, paid with a reported tension of 1.1."""
    import solver.fitting as fitting

    d = solver.fit(NO_NEWTON_AT_OWN_TENSION, True, "rational").diagnostics
    assert d.converged and d.tension_scale == fitting.TENSION_STEPS[0]
    assert any("did not converge (Newton)" in note for note in d.notes)
    assert fallback_calls == []
    assert d.off_point_peaks == [] and d.max_curvature_mismatch <= 1e-6


#: A random wavy closed curve (4 decimals) on which the εκ trigonometric basis at its default
#: a gets no Newton solution (5,000 steps, then the least-squares fallback: ~0.9 s).
NO_NEWTON_TRIG = [
    [1.0652, 0.2926], [1.0655, 0.3198], [1.065, 0.348], [0.9917, 0.6457], [0.0746, 0.8881],
    [-1.2494, 0.0013], [-1.2158, -0.033], [-0.4421, -0.3133], [-0.3482, -0.3135], [-0.2302, -0.35],
    [-0.2059, -0.3851], [-0.0695, -0.6535], [-0.0576, -0.67], [0.8185, -0.6765], [0.844, -0.6338],
]  # fmt: skip


def test_without_fallbacks_a_failed_newton_solve_is_returned_as_it_stands(fallback_calls):
    """``fallbacks=False`` (the raster fit's nudges): no least-squares fallback, no raised
    tension; the curve comes back unconverged within ``max_iterations``, warm and cold."""
    d = solver.fit(NO_NEWTON_AT_OWN_TENSION, True, "rational", fallbacks=False, max_iterations=300).diagnostics
    assert d.status == "max-iterations" and d.tension_scale == 1.0 and d.iterations <= 300
    trig = solver.fit(NO_NEWTON_TRIG, True, "epsilon-trig", fallbacks=False, max_iterations=300)
    assert trig.diagnostics.status == "max-iterations" and trig.diagnostics.iterations <= 300
    warm = solver.fit(np.asarray(NO_NEWTON_TRIG) * 1.001, True, "epsilon-trig", state=trig.state,
                      fallbacks=False, max_iterations=300)  # fmt: skip
    assert not warm.diagnostics.converged and warm.diagnostics.iterations <= 600
    assert fallback_calls == []
    # with them (the default), the same solves call the fallback or raise the tension
    assert solver.fit(NO_NEWTON_AT_OWN_TENSION, True, "rational", max_iterations=300).diagnostics.tension_scale > 1.0
    solver.fit(NO_NEWTON_TRIG, True, "epsilon-trig", max_iterations=300)
    assert fallback_calls


def test_a_plain_fixed_point_that_is_no_solution_ends_newton_after_one_attempt_per_zone():
    """The elephant's 5-point open curve, trigonometric basis at a = 0.55: the plain
    iteration settles on a fixed point whose merit is not small, and every Newton attempt
    from it fails. The solve stops once each activation zone has failed from there (and its
    stuck points' restarts, local_global.KICKS, have not helped), as ``stalled`` with a note
    that says so, not ``max-iterations`` (before the zone rule: plain steps at that point until
    all 5,000 steps were spent); with the fallbacks (the default) the curve still
    interpolates its points."""
    curve = json.loads((SHARED / "reference-shapes" / "salvipeter-ekcurves-elephant.json").read_text())["curves"][8]
    assert not curve["closed"] and len(curve["points"]) == 5
    d = solver.fit(curve["points"], False, "epsilon-trig", a=0.55, fallbacks=False).diagnostics
    assert d.status == "stalled" and not d.converged
    assert any(n.startswith(f"stopped after {d.iterations} iterations at a fixed point") for n in d.notes)
    assert not any("max_iterations" in n for n in d.notes)
    assert d.iterations < 500 and d.plain_iterations < d.iterations
    full = solver.fit(curve["points"], False, "epsilon-trig", a=0.55).diagnostics
    assert full.iterations < 1000
    assert full.max_interpolation_error <= 1e-9 * np.hypot(*np.ptp(np.asarray(curve["points"]), axis=0))


def test_clamped_weights_converge_at_their_own_tension_without_crawling():
    """Clamped weights make segments nearly circular, where the vertex row goes flat in t
    (solver.local_global.FLAT): on 40 seeded random stars the rule's own tension (μ = 1)
    serves at least 36 (before the flat rows were handled: 30, the rest raised to 1.1) in
    under 40,000 iterations together (27,409 measured; before: 94,382, each Newton attempt
    thrown off by bounds activated on meaningless vertex estimates)."""
    from tests.solver.test_family_properties import _sample

    rng = np.random.default_rng(2026)
    fits = [solver.fit(_sample(rng, True), True, "rational") for _ in range(40)]
    assert all(c.diagnostics.converged and not c.diagnostics.off_point_peaks for c in fits)
    assert sum(c.diagnostics.tension_scale == 1.0 for c in fits) >= 36
    assert sum(c.diagnostics.iterations for c in fits) < 40_000


def _extrema_of_abs_curvature(ss, samples=4001):
    t = np.linspace(0.0, 1.0, samples)
    k = np.abs(ss.curvature(np.zeros(samples, dtype=np.int64), t))
    d = np.diff(k)
    s = np.sign(d[np.abs(d) > 1e-12 * k.max()])
    return int(np.sum(s[1:] != s[:-1]))


def test_trig_segment_itself_can_have_three_curvature_extrema():
    """Why epsilon-trig may peak off the points (README, known limitations): one segment of the
    basis of eq. 17 on a symmetric polygon with a wide apex has three |κ| extrema at a = 0.6
    (a maximum in the middle, minima beside it, |κ| rising to both ends), so any curve made
    of such a segment has a |κ| maximum at a join; at a = 0.9 the same polygon has one."""
    from solver import bases
    from solver.segments import SegmentSet

    half = np.radians(150.0) / 2
    poly = np.array([[[-np.sin(half), -np.cos(half)], [0.0, 0.0], [np.sin(half), -np.cos(half)]]])
    assert _extrema_of_abs_curvature(SegmentSet(poly, bases.TRIG, np.array([0.6]))) == 3
    assert _extrema_of_abs_curvature(SegmentSet(poly, bases.TRIG, np.array([0.9]))) == 1
    # the cubic εκ basis on the same polygon keeps one extremum (its maxima stay at the points)
    assert _extrema_of_abs_curvature(SegmentSet(poly, bases.EPSILON, np.array([0.6 + 0.1]))) == 1


def test_a_broken_down_rule_solve_returns_the_first_finite_retry_unconverged(monkeypatch):
    """When the rule's own weights break down numerically (seen with min-eccentricity weights on
    a spiky 24-point star, whose retries at raised tensions all ran out of iterations) the fit
    answers with the first finite retry, reported unconverged with its tension and a note, not
    with an error. The breakdown is forced here on the first solve: the real case takes a minute."""
    import solver.fitting as fitting
    from tests.solver.test_family_properties import _sample

    real = fitting._solve_family
    calls: list[str] = []

    def first_breaks_down(*args, **kwargs):
        solved = real(*args, **kwargs)
        if not calls:
            solved.status = "non-finite"
        calls.append(solved.status)
        return solved

    monkeypatch.setattr(fitting, "_solve_family", first_breaks_down)
    star = _sample(np.random.default_rng(2026), True)
    curve = solver.fit(star, True, "rational", max_iterations=3, method="plain")  # no fallbacks: quick
    d = curve.diagnostics
    assert calls[0] == "non-finite" and len(calls) == 1 + len(fitting.TENSION_STEPS)
    assert not d.converged and d.status == "max-iterations"
    assert d.tension_scale == fitting.TENSION_STEPS[0] and "returned unconverged" in d.notes[-1]
    assert np.isfinite(curve.controls).all() and d.iterations >= 3 * len(calls)
    monkeypatch.setattr(fitting, "_solve_family", real)
    with pytest.raises(solver.SolverError):  # every attempt broken down: still an error
        monkeypatch.setattr(fitting, "_solve_family", lambda *a, **k: _broken(real(*a, **k)))
        solver.fit(star, True, "rational", max_iterations=3, method="plain")


def _broken(solved):
    solved.status = "non-finite"
    return solved


@pytest.mark.parametrize("kind", ["trig", "rational"])
def test_basis_segment_derivatives_are_those_of_the_points(kind):
    """SegmentSet.derivatives of the basis families (one compiled pass): each order matches
    central differences of the order below, and the points are those of the basis sum."""
    from solver.segments import SegmentSet

    rng = np.random.default_rng(5)
    code = bases.TRIG if kind == "trig" else bases.RATIONAL
    ctrl = rng.normal(size=(6, 3, 2))
    shapes = rng.uniform(0.55, 0.95, 6) if kind == "trig" else rng.uniform(0.3, 3.0, 6)
    ss = SegmentSet(ctrl, code, shapes)
    segs = np.repeat(np.arange(6), 5)
    t = np.tile(np.linspace(0.1, 0.9, 5), 6)
    h = 1e-5
    lo, hi = ss.derivatives(segs, t - h), ss.derivatives(segs, t + h)
    der = ss.derivatives(segs, t)
    for order in range(3):
        assert np.allclose((hi[order] - lo[order]) / (2 * h), der[order + 1], rtol=1e-6, atol=1e-6)
    b = np.array([bases.series_many(code, np.array([u]), np.array([shapes[s]]))[0, :, 0]
                  for s, u in zip(segs, t, strict=True)])
    assert np.allclose(der[0], np.einsum("kj,kjd->kd", b, ctrl[segs]), rtol=0, atol=1e-14)
