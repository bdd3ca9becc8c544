"""Cubic Hermite κ-curves [YAN21, ch. 4.3–4.4 and 7]: tangent and curvature control per point.

Every input point P_i gets a tangent direction T_i and a curvature k_i; those not given
take the values of the κ-curve through the same points ([YAN21] §7.4), so an input with no
overrides reproduces the κ-curve. The curve between P_i and P_{i+1} (a *span*) is two
primitives meeting at a join Q₂ (Algorithm 4): with

    Q₁ = P_i + a·T_i,   Q₃ = P_{i+1} − b·T_{i+1},   Q₂ = (1 − λ)·Q₁ + λ·Q₃,

the left primitive is the *hybrid* curve of (P_i, Q₁, Q₂) and the right one that of
(P_{i+1}, Q₃, Q₂) traversed backwards. A hybrid (§4.4) is the quadratic of its three points
when (Q₂ − Q₁)·(Q₁ − Q₀) >= |Q₁ − Q₀|² (its vertex is at or before Q₀, so |κ| falls
monotonically from Q₀) and otherwise the restricted cubic of eq. 4.14, whose |κ| also falls
from Q₀ over a larger region (−2a <= x <= 4a in the frame of §4.3.3); on the boundary the
two coincide. Three conditions fix (a, b, λ): κ at P_i is k_i, κ at P_{i+1} is k_{i+1}, and
|κ| is continuous at Q₂ (eq. 7.2/7.3). They are solved per span, locally, from the κ-curve's
own values and then 12 fixed starts: MINPACK's hybrid Powell method (``scipy.optimize.root``,
``hybr``) on (log a, log b, logit λ), which keeps the bounds without a bounded solver, stops
at the first root whose pieces keep |κ| monotone; a span that no start solves gets one
bounded least-squares polish (scipy's ``trf``) of its best start, the curve it returns.

An open curve's first and last spans have one primitive each (the κ-curve's end pieces):
the one from P_1 backwards to P_0 with b the only unknown, likewise at the other end; the
ends take the tangent the primitive gives them.

Inputs the construction cannot honour (§7.6: no a, b > 0 and λ ∈ (0, 1) meet the three
conditions, or a primitive leaves its monotone region) are reported in the diagnostics,
naming the points of the span, with ``converged: false``; the curve returned is the best
the span could do, never a silently different one.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from scipy.optimize import least_squares, root

from solver.curve import Curve
from solver.diagnostics import OFF_POINT_NOTE, measure_curve, off_point_notes
from solver.errors import InvalidOptionError
from solver.points import FloatArray, Frame, IntArray
from solver.segments import SegmentSet

#: Relative residual (curvatures times the chord) below which a span counts as solved.
SPAN_TOLERANCE = 1e-10
#: Samples per primitive for the monotone-curvature check, and its relative slack.
MONOTONE_SAMPLES = 65
MONOTONE_SLACK = 1e-9
#: Restarts of a span solve: arms a = b = f·chord with λ = ½.
RESTARTS = (1.0 / 3.0, 0.5, 0.2, 1.0)
#: Lower bound of a, b (relative to the chord) and distance of λ from 0 and 1.
MIN_ARM = 1e-9
#: Function evaluations per start of the root finder (one evaluation is ~4 µs), and of the
#: least-squares polish of an unsolved span's best start.
ROOT_EVALS = 200
POLISH_EVALS = 100
#: |κ| standing in for a cusp's (a zero first derivative): large, finite for the solvers.
CUSP_CURVATURE = 1e12
#: A tangent shorter than this (unit box) is a collapsed segment's: it has no direction.
DEGENERATE_SPEED = 1e-12


def hybrid(q0: FloatArray, q1: FloatArray, q2: FloatArray) -> FloatArray:
    """Cubic control points (4, 2) of the hybrid primitive of (q0, q1, q2) (§4.4, eq. 4.14)."""
    e = q1 - q0
    ee = float(e @ e)
    c2 = (2.0 * q1 + q2) / 3.0
    if float((q2 - q1) @ e) >= ee or ee == 0.0:
        return np.array([q0, q0 + 2.0 / 3.0 * (q1 - q0), q2 + 2.0 / 3.0 * (q1 - q2), q2])  # the quadratic
    c1 = q0 + 0.5 * float((c2 - q0) @ e) / ee * e
    return np.array([q0, c1, c2, q2])


def _start_curvature(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """Signed curvature at t = 0 of a cubic whose first control points are a, b, c (2/3·d₀×d₁/|d₀|³)."""
    d0x, d0y, d1x, d1y = bx - ax, by - ay, cx - bx, cy - by
    cross = d0x * d1y - d0y * d1x
    speed = math.hypot(d0x, d0y) ** 3
    if speed == 0.0:
        return math.copysign(CUSP_CURVATURE, cross)
    return 2.0 / 3.0 * cross / speed


def end_curvatures(c: FloatArray) -> tuple[float, float]:
    """Signed curvature of a cubic Bézier at t = 0 and t = 1 (a cusp: ±``CUSP_CURVATURE``)."""
    (p0x, p0y), (p1x, p1y), (p2x, p2y), (p3x, p3y) = (map(float, q) for q in c)
    return _start_curvature(p0x, p0y, p1x, p1y, p2x, p2y), -_start_curvature(p3x, p3y, p2x, p2y, p1x, p1y)


def _hybrid_inner(
    q0x: float, q0y: float, q1x: float, q1y: float, q2x: float, q2y: float
) -> tuple[float, float, float, float]:
    """The inner control points of :func:`hybrid` (floats: the span residual's hot path)."""
    ex, ey = q1x - q0x, q1y - q0y
    ee = ex * ex + ey * ey
    if (q2x - q1x) * ex + (q2y - q1y) * ey >= ee or ee == 0.0:  # the quadratic
        return (q0x + 2.0 / 3.0 * ex, q0y + 2.0 / 3.0 * ey,
                q2x + 2.0 / 3.0 * (q1x - q2x), q2y + 2.0 / 3.0 * (q1y - q2y))  # fmt: skip
    c2x, c2y = (2.0 * q1x + q2x) / 3.0, (2.0 * q1y + q2y) / 3.0
    f = 0.5 * ((c2x - q0x) * ex + (c2y - q0y) * ey) / ee
    return q0x + f * ex, q0y + f * ey, c2x, c2y


def span_pieces(
    p0: FloatArray, t0: FloatArray, p1: FloatArray, t1: FloatArray, x: FloatArray
) -> tuple[FloatArray, FloatArray]:  # noqa: E501
    """The span's two cubics (forward order) for x = (a, b, λ)."""
    a, b, lam = x
    q1 = p0 + a * t0
    q3 = p1 - b * t1
    q2 = (1.0 - lam) * q1 + lam * q3
    return hybrid(p0, q1, q2), hybrid(p1, q3, q2)[::-1].copy()


def _span_residual(x: FloatArray, p0: FloatArray, t0: FloatArray, k0: float, p1: FloatArray, t1: FloatArray,
                   k1: float, chord: float) -> FloatArray:  # fmt: skip
    """The three conditions of :func:`span_pieces` at x = (a, b, λ), times the chord.

    Scalar arithmetic (4 µs, where the same with numpy's small arrays took 45): the solvers
    evaluate it hundreds of times per span. Equal to building the pieces and taking
    :func:`end_curvatures` to the last bit or two (a test compares them).
    """
    a, b, lam = float(x[0]), float(x[1]), float(x[2])
    p0x, p0y, p1x, p1y = float(p0[0]), float(p0[1]), float(p1[0]), float(p1[1])
    q1x, q1y = p0x + a * float(t0[0]), p0y + a * float(t0[1])
    q3x, q3y = p1x - b * float(t1[0]), p1y - b * float(t1[1])
    q2x, q2y = (1.0 - lam) * q1x + lam * q3x, (1.0 - lam) * q1y + lam * q3y
    l1x, l1y, l2x, l2y = _hybrid_inner(p0x, p0y, q1x, q1y, q2x, q2y)  # left: P_i, l1, l2, Q₂
    h1x, h1y, h2x, h2y = _hybrid_inner(p1x, p1y, q3x, q3y, q2x, q2y)  # right, reversed: P_j, h1, h2, Q₂
    kl0 = _start_curvature(p0x, p0y, l1x, l1y, l2x, l2y)
    kl1 = -_start_curvature(q2x, q2y, l2x, l2y, l1x, l1y)
    kr0 = _start_curvature(q2x, q2y, h2x, h2y, h1x, h1y)
    kr1 = -_start_curvature(p1x, p1y, h1x, h1y, h2x, h2y)
    return np.array([(kl0 - k0) * chord, (kr1 - k1) * chord, (abs(kl1) - abs(kr0)) * chord])


def _solve_span(
    args: tuple[Any, ...], starts: list[list[float]], chord: float
) -> tuple[FloatArray, FloatArray, int, bool]:
    """(a, b, λ) of a span from the first start that reaches a valid root; see the module notes.

    Returns x, the residual there, the evaluations spent, and whether x is a valid root
    (residual within ``SPAN_TOLERANCE``, a and b at least ``MIN_ARM`` chords, λ within
    ``MIN_ARM`` of (0, 1), and both pieces' |κ| monotone away from the points). The root finder
    works on u = (log(a/chord), log(b/chord), logit λ): any u is a valid (a, b, λ), so no
    bounds are needed. scipy's bounded ``trf`` on (a, b, λ) directly, used before, spent
    ~0.5 ms of its own per evaluation and ran every start of an unsolvable span to its 300
    evaluations: 1.4 s per such span, where this takes ~20–35 ms (``bench/hermite.py``, 167
    spans of seeded overrides: 78 solved where trf solved 76, the 75 both solve at the same root).
    """
    p0, t0, _, p1, t1, _, _ = args
    lo = MIN_ARM * chord

    def x_of(u: FloatArray) -> FloatArray:
        v = np.clip(u, -40.0, 40.0)
        return np.array([chord * math.exp(v[0]), chord * math.exp(v[1]), 1.0 / (1.0 + math.exp(-v[2]))])

    def u_of(x: FloatArray | list[float]) -> FloatArray:
        a, b, lam = (
            max(float(x[0]), 2.0 * lo),
            max(float(x[1]), 2.0 * lo),
            min(max(float(x[2]), MIN_ARM), 1.0 - MIN_ARM),
        )
        return np.array([math.log(a / chord), math.log(b / chord), math.log(lam / (1.0 - lam))])

    def valid(x: FloatArray, fun: FloatArray) -> bool:
        if not (float(np.max(np.abs(fun))) <= SPAN_TOLERANCE and x[0] >= lo and x[1] >= lo):
            return False
        if not MIN_ARM <= x[2] <= 1.0 - MIN_ARM:
            return False
        lp, rp = span_pieces(p0, t0, p1, t1, x)
        return monotone(lp, from_start=True) and monotone(rp, from_start=False)

    evals = 0
    best: tuple[float, FloatArray, FloatArray] | None = None
    for start in starts:
        got = root(lambda u: _span_residual(x_of(u), *args), u_of(start), method="hybr",
                   options={"xtol": 1e-15, "maxfev": ROOT_EVALS})  # fmt: skip
        evals += int(got.nfev)
        x = x_of(got.x)
        fun = _span_residual(x, *args)
        if valid(x, fun):
            return x, fun, evals, True
        cost = float(fun @ fun)
        if best is None or cost < best[0]:
            best = (cost, x, fun)
    assert best is not None
    box = ([lo, lo, MIN_ARM], [np.inf, np.inf, 1.0 - MIN_ARM])
    x0 = np.clip(best[1], box[0], box[1])
    polished = least_squares(_span_residual, x0, args=args, bounds=box, xtol=1e-15, ftol=1e-15, gtol=1e-15,
                             max_nfev=POLISH_EVALS)  # fmt: skip
    evals += int(polished.nfev)
    fun = np.asarray(polished.fun)
    if float(fun @ fun) < best[0]:
        return polished.x, fun, evals, valid(polished.x, fun)
    return best[1], best[2], evals, False


def _end_piece(p_in: FloatArray, t_in: FloatArray, p_end: FloatArray, b: float, at_start: bool) -> FloatArray:
    """The single primitive of an open curve's end span, forward order."""
    if at_start:  # from P_0 to P_1: the hybrid of (P_1, P_1 − b·T_1, P_0) reversed
        return hybrid(p_in, p_in - b * t_in, p_end)[::-1].copy()
    return hybrid(p_in, p_in + b * t_in, p_end)


def _end_residual(x: FloatArray, p_in: FloatArray, t_in: FloatArray, p_end: FloatArray, k: float, chord: float,
                  at_start: bool) -> FloatArray:  # fmt: skip
    """Curvature residual at the input point of an open curve's end primitive."""
    piece = _end_piece(p_in, t_in, p_end, float(x[0]), at_start)
    kk = end_curvatures(piece)[1 if at_start else 0]
    return np.array([(kk - k) * chord])


def monotone(c: FloatArray, from_start: bool) -> bool:
    """Whether |κ| of cubic ``c`` falls monotonically away from its start (or its end)."""
    ss = SegmentSet(c[None])
    t = np.linspace(0.0, 1.0, MONOTONE_SAMPLES)
    k = np.abs(ss.curvature(np.zeros(MONOTONE_SAMPLES, dtype=np.int64), t))
    if not np.all(np.isfinite(k)):
        return False
    step = np.diff(k if from_start else k[::-1])
    return bool(np.all(step <= MONOTONE_SLACK * float(np.max(k))))


def _per_point(name: str, value: Any, n: int, positive: bool) -> list[float | None]:
    """A length-n list of numbers or nulls (None: take the κ-curve's value)."""
    field = f"options.{name}"
    if not isinstance(value, list | tuple | np.ndarray) or len(value) != n:
        raise InvalidOptionError(
            f'option "{name}" must be a list of {n} numbers or nulls, one per point', field=field
        )
    out: list[float | None] = []
    for i, v in enumerate(value):
        if v is None:
            out.append(None)
            continue
        if (
            isinstance(v, bool)
            or not isinstance(v, int | float | np.integer | np.floating)
            or not np.isfinite(v)
        ):
            raise InvalidOptionError(
                f'option "{name}" must hold finite numbers or nulls', field=f"{field}[{i}]"
            )
        if positive and not float(v) > 0.0:
            raise InvalidOptionError(f'option "{name}" values must be positive (a curvature magnitude)',
                                     field=f"{field}[{i}]")  # fmt: skip
        out.append(float(v))
    return out


def _point_frames(
    ss: SegmentSet, segs: IntArray, ts: FloatArray, closed: bool, pts: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Unit tangent and signed curvature of the κ-curve at each input point.

    A boundary solution can collapse a point's segment to the point itself (all three
    control points equal: integer-grid input does this), where the segment has no tangent
    and |κ| is undefined; such a point takes both from the neighbouring segment that meets it
    there (the κ-curve is G1 through the point), and the chord of its neighbours if that one
    is degenerate too.
    """
    m = len(ss)
    tan = ss.tangent(segs, ts)
    kap = ss.curvature(segs, ts)
    speed = np.hypot(tan[:, 0], tan[:, 1])
    for i in np.flatnonzero(~(speed > DEGENERATE_SPEED)).tolist():
        s, before = int(segs[i]), float(ts[i]) <= 0.5
        # the segment before meets the point at its end, the one after at its start
        other, at = (s - 1, np.ones(1)) if before else (s + 1, np.zeros(1))
        if closed:
            other %= m
        if 0 <= other < m and other != s:
            v = ss.tangent(np.array([other]), at)[0]
            if np.hypot(*v) > DEGENERATE_SPEED:
                tan[i] = v
                kap[i] = ss.curvature(np.array([other]), at)[0]
                continue
        n = len(pts)
        lo, hi = (i - 1) % n if closed else max(i - 1, 0), (i + 1) % n if closed else min(i + 1, n - 1)
        tan[i] = pts[hi] - pts[lo]
        kap[i] = 0.0
    tan = tan / np.hypot(tan[:, 0], tan[:, 1])[:, None]
    return tan, kap


def fit_hermite(points: FloatArray, closed: bool, params: dict[str, Any], options: dict[str, Any],
                state: Any) -> Curve:  # fmt: skip
    """Fit the Hermite family (see the module notes); ``params`` holds ``tangents``/``curvatures``."""
    from solver.fitting import fit

    n = len(points)
    tangents = _per_point("tangents", params["tangents"], n, False) if "tangents" in params else [None] * n
    curvatures = (
        _per_point("curvatures", params["curvatures"], n, True) if "curvatures" in params else [None] * n
    )
    if not closed:
        for name, vals in (("tangents", tangents), ("curvatures", curvatures)):
            for i in (0, n - 1):
                if vals[i] is not None:
                    raise InvalidOptionError(f'option "{name}": the ends of an open curve take the value of their '
                                             "end piece; give null there", field=f"options.{name}[{i}]")  # fmt: skip
    base = fit(points, closed, "kappa", state=state, **options)
    if base.diagnostics.straight or base.diagnostics.merged:
        if any(v is not None for v in tangents + curvatures):
            raise InvalidOptionError("tangent and curvature overrides need distinct, non-collinear points",
                                     field="options.tangents")  # fmt: skip
        # no span to solve: the κ-curve's straight or merged answer, its Hermite residual 0
        return replace(base, family="hermite",
                       diagnostics=replace(base.diagnostics, residuals={**base.diagnostics.residuals, "hermite": 0.0}))  # fmt: skip
    frame = Frame.of(points)
    unit_pts = frame.to_unit(points)
    ss = SegmentSet(frame.to_unit(base.controls))
    segs, ts = base.segment_of_point, base.t_of_point
    tan, kap = _point_frames(ss, segs, ts, closed, unit_pts)
    t_dir = tan.copy()
    k_val = kap.copy()
    for i in range(n):
        angle, size = tangents[i], curvatures[i]
        if angle is not None:
            t_dir[i] = (np.cos(angle), np.sin(angle))
        if size is not None:
            k_val[i] = np.sign(kap[i]) * size * frame.scale
    ctrl_q = ss.controls

    def sub(seg: int, t0: float, t1: float) -> FloatArray:
        """Control points of quadratic segment ``seg`` restricted to [t0, t1] (blossoms)."""
        a, b, c = ctrl_q[seg]

        def blossom(u: float, v: float) -> FloatArray:
            out: FloatArray = (1 - u) * (1 - v) * a + ((1 - u) * v + u * (1 - v)) * b + u * v * c
            return out

        return np.array([blossom(t0, t0), blossom(t0, t1), blossom(t1, t1)])

    span_count = n if closed else n - 1
    cubics: list[FloatArray] = []
    first_piece = np.zeros(n, dtype=np.int64)
    failures: list[str] = []
    worst = 0.0
    iterations = 0
    overridden = [i for i in range(n) if tangents[i] is not None or curvatures[i] is not None]
    for i in range(span_count):
        j = (i + 1) % n
        first_piece[i] = len(cubics)
        p0, p1 = unit_pts[i], unit_pts[j]
        chord = float(np.hypot(*(p1 - p0)))
        if i not in overridden and j not in overridden:
            # both ends keep the κ-curve's tangent and curvature: its own pieces of the span
            # are the span's solution (quadratic hybrids, §7.4), including those of boundary
            # solutions, where one piece has zero length and is dropped
            halves = []
            if closed or i > 0:  # the piece from P_i (an open curve's start has none)
                halves.append((segs[i], ts[i], 1.0))
            if closed or j < n - 1:  # the piece into P_j (an open curve's end has none)
                halves.append((segs[j], 0.0, ts[j]))
            for seg, t0, t1 in halves:
                if t1 - t0 <= 0.0:
                    continue
                q = sub(int(seg), float(t0), float(t1))
                cubics.append(
                    np.array([q[0], q[0] + 2.0 / 3.0 * (q[1] - q[0]), q[2] + 2.0 / 3.0 * (q[1] - q[2]), q[2]])
                )
            continue
        if not closed and (i == 0 or i == n - 2):  # an end span: one primitive, unknown b
            at_start = i == 0
            inner, outer = (j, i) if at_start else (i, j)  # the interior point and the curve's end
            guess = sub(int(segs[j]), 0.0, float(ts[j])) if at_start else sub(int(segs[i]), float(ts[i]), 1.0)
            p_in, p_out = unit_pts[inner], unit_pts[outer]
            b0 = float(np.hypot(*(guess[1] - p_in))) or chord / 3.0
            sol = least_squares(_end_residual, [b0], args=(p_in, t_dir[inner], p_out, float(k_val[inner]), chord,
                                at_start), bounds=([MIN_ARM * chord], [np.inf]), xtol=1e-15, ftol=1e-15,
                                gtol=1e-15)  # fmt: skip
            piece = _end_piece(p_in, t_dir[inner], p_out, float(sol.x[0]), at_start)
            resid = float(np.max(np.abs(sol.fun)))
            iterations += int(sol.nfev)
            ok = monotone(piece, from_start=not at_start)
            cubics.append(piece)
        else:
            left = sub(int(segs[i]), float(ts[i]), 1.0)
            right = sub(int(segs[j]), 0.0, float(ts[j]))
            a0 = float(np.hypot(*(left[1] - p0)))
            b0 = float(np.hypot(*(right[1] - p1)))
            span = float(np.hypot(*(right[1] - left[1])))
            lam0 = float(np.hypot(*(left[2] - left[1]))) / span if span > 0 else 0.5
            if not (a0 > MIN_ARM * chord and b0 > MIN_ARM * chord and MIN_ARM < lam0 < 1 - MIN_ARM):
                a0, b0, lam0 = chord / 3.0, chord / 3.0, 0.5  # a κ boundary solution: start afresh
            args = (p0, t_dir[i], float(k_val[i]), p1, t_dir[j], float(k_val[j]), chord)
            # the κ-curve's own arms first; the system may have several roots (eq. 7.2 is a
            # cubic in λ) and only those whose pieces keep |κ| monotone are the curve asked
            # for, so other starts are tried until one gives such a root
            starts = [
                [a0, b0, lam0],
                *([f * chord, f * chord, lam] for lam in (0.5, 0.25, 0.75) for f in RESTARTS),
            ]
            x, fun, evals, ok = _solve_span(args, starts, chord)
            iterations += evals
            lp, rp = span_pieces(p0, t_dir[i], p1, t_dir[j], x)
            resid = float(np.max(np.abs(fun)))
            cubics.extend([lp, rp])
        worst = max(worst, resid)
        if resid > SPAN_TOLERANCE or not ok:
            why = (
                "no arms a, b > 0 and join λ in (0, 1) meet the tangents and curvatures"
                if resid > SPAN_TOLERANCE
                else "|κ| would not fall monotonically from the points (outside the primitive's valid region)"
            )
            failures.append(f"span between input points {i} and {j}: {why} (residual {resid:.1e})")
    controls = frame.from_unit(np.array(cubics))
    seg_of_point = first_piece.copy()
    t_of_point = np.zeros(n)
    if not closed:
        seg_of_point[n - 1] = len(cubics) - 1
        t_of_point[n - 1] = 1.0
    joined = SegmentSet(controls)
    measured = measure_curve(joined, closed, points, seg_of_point, t_of_point, int(options.get("samples", 64)),
                             float(options.get("peak_tolerance", 1e-6)),
                             boundary=frozenset(base.diagnostics.boundary_points))  # fmt: skip
    d0 = base.diagnostics
    notes = [note for note in d0.notes if OFF_POINT_NOTE not in note] + failures
    notes.extend(off_point_notes(measured["peaks"]))  # type: ignore[arg-type]
    if overridden:
        notes.append(f"tangent or curvature set at input points {overridden}; the rest take the κ-curve's")
    status = "unreachable" if failures else d0.status
    diagnostics = replace(
        d0,
        converged=status == "converged",
        status=status,
        iterations=d0.iterations + iterations,
        residuals={**d0.residuals, "hermite": worst},
        notes=notes,
        **measured,  # type: ignore[arg-type]
    )
    kinds = ("cubic",) * len(cubics)
    return Curve(
        controls, kinds, closed, "hermite", points, seg_of_point, t_of_point, diagnostics, base.state
    )
