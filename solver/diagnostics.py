"""Diagnostics measured on the returned segments: interpolation, curvature peaks, joins.

Nothing here trusts the solver: the curve is re-evaluated from its control points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit

from solver import bezier
from solver.curve import Join, Peak, PointReport
from solver.points import FloatArray, IntArray
from solver.segments import SegmentSet, basis_derivatives, poly_curvature, poly_derivatives

#: Cap on the root-finding steps that locate a sampled |κ| maximum, and the parameter step
#: below which they stop (near the root d|κ|/dt is rounding noise and steps creep by ulps).
REFINE_STEPS = 40
ROOT_STEP = 1e-14
#: ... or once the slope is this small relative to its values at the bracket ends.
ROOT_SLOPE = 1e-13
#: Up to this many peak-point pairs the nearest input point of each peak comes from the full
#: distance matrix; beyond it from a k-d tree (memory stays linear for 10,000-point curves).
DENSE_NEAREST = 250_000
#: A segment whose |κ| varies by less than this (relative) is an arc of constant curvature.
CONSTANT = 1e-8
#: |κ| below this (in 1 / bounding-box side) counts as straight: no peak is sought there.
FLAT_CURVATURE = 1e-9


@dataclass(frozen=True, slots=True)
class Measured:
    """Measured properties, before they are packed into :class:`solver.curve.Diagnostics`."""

    errors: FloatArray
    curvature_at_points: FloatArray
    peaks: list[Peak]
    joins: list[Join]


def _abs_curvature(ss: SegmentSet, segs: IntArray, t: FloatArray) -> FloatArray:
    """|κ| of segments ``segs`` at parameters ``t`` (both (k,)), cusps as the largest float."""
    k = np.abs(ss.curvature(segs, t))
    return np.where(np.isfinite(k), k, np.finfo(float).max)


def _refine(ss: SegmentSet, segs: IntArray, lo: FloatArray, hi: FloatArray, guess: FloatArray) -> FloatArray:
    """Each candidate's |κ| maximum in its bracket (see :func:`_refine_numpy`).

    One compiled call where the segments allow (polynomial of degree 1–3, or a three-point
    basis): the same steps and numbers, bit for bit; numpy otherwise.
    """
    segs = np.ascontiguousarray(segs, dtype=np.int64)
    if ss.basis is None and 2 <= ss.controls.shape[1] <= 4:
        return _refine_compiled(-1, ss.controls, _NO_SHAPES, segs, lo, hi, guess, REFINE_STEPS, ROOT_STEP, ROOT_SLOPE)
    if ss.basis is not None and ss.shapes is not None:
        shapes = np.ascontiguousarray(ss.shapes, dtype=np.float64)
        return _refine_compiled(ss.basis, ss.controls, shapes, segs, lo, hi, guess, REFINE_STEPS, ROOT_STEP,
                                ROOT_SLOPE)  # fmt: skip
    return _refine_numpy(ss, segs, lo, hi, guess)


_NO_SHAPES = np.zeros(0)


@njit(cache=True, error_model="numpy")
def _slopes(kind: int, controls: FloatArray, shapes: FloatArray, segs: IntArray, t: FloatArray) -> FloatArray:
    """:meth:`SegmentSet.kappa_slope` (``kind`` −1: polynomial segments, else a basis kind)."""
    if kind < 0:
        der = poly_derivatives(controls, segs, t)
    else:
        der = basis_derivatives(kind, controls, shapes, segs, t)
    out = np.empty(t.shape[0])
    for i in range(t.shape[0]):
        vx, vy = der[i, 1, 0], der[i, 1, 1]
        ax, ay = der[i, 2, 0], der[i, 2, 1]
        jx, jy = der[i, 3, 0], der[i, 3, 1]
        va = vx * ay - vy * ax
        slope = (vx * jy - vy * jx) * (vx * vx + vy * vy) - 3.0 * va * (vx * ax + vy * ay)
        out[i] = np.sign(va) * slope
    return out


@njit(cache=True, error_model="numpy")
def _refine_compiled(
    kind: int, controls: FloatArray, shapes: FloatArray, segs: IntArray, lo: FloatArray, hi: FloatArray,
    guess: FloatArray, steps: int, root_step: float, root_slope: float,
) -> FloatArray:  # fmt: skip
    """:func:`_refine_numpy`'s loop, every candidate in step (the same stopping test on all)."""
    n = lo.shape[0]
    a, b = lo.copy(), hi.copy()
    ga = _slopes(kind, controls, shapes, segs, a)
    gb = _slopes(kind, controls, shapes, segs, b)
    ok = np.empty(n, dtype=np.bool_)
    noise = np.empty(n)
    for i in range(n):
        ok[i] = ga[i] > 0.0 and gb[i] < 0.0
        if not ok[i]:
            ga[i], gb[i] = 1.0, -1.0
        noise[i] = root_slope * max(abs(ga[i]), abs(gb[i]))
    side = np.zeros(n)
    x_old = np.full(n, np.inf)
    x = 0.5 * (a + b)
    for _ in range(steps):
        for i in range(n):
            xi = b[i] - gb[i] * (b[i] - a[i]) / (gb[i] - ga[i])
            x[i] = xi if (xi > a[i] and xi < b[i]) else 0.5 * (a[i] + b[i])
        gx = _slopes(kind, controls, shapes, segs, x)
        done = True
        for i in range(n):
            pos = gx[i] > 0.0
            if pos and side[i] > 0:
                gb[i] = 0.5 * gb[i]
            if not pos and side[i] < 0:
                ga[i] = 0.5 * ga[i]
            if pos:
                a[i], ga[i] = x[i], gx[i]
            else:
                b[i], gb[i] = x[i], gx[i]
            side[i] = 1.0 if pos else -1.0
            if not (b[i] - a[i] <= 4e-16 or abs(x[i] - x_old[i]) <= root_step or abs(gx[i]) <= noise[i]
                    or not ok[i]):  # fmt: skip
                done = False
        if done:
            break
        x_old[:] = x
    out = np.empty(n)
    for i in range(n):
        if not ok[i]:
            out[i] = guess[i]
        elif b[i] - a[i] <= 4e-16:
            out[i] = 0.5 * (a[i] + b[i])
        else:
            out[i] = x[i]
    return out


def _refine_numpy(ss: SegmentSet, segs: IntArray, lo: FloatArray, hi: FloatArray, guess: FloatArray) -> FloatArray:
    """Locate each sampled maximum of |κ| to rounding: a root of d|κ|/dt in its bracket.

    The Illinois variant of regula falsi on the exact slope (:meth:`SegmentSet.kappa_slope`:
    κ′ ∝ (v × j)|v|² − 3 (v × a)(v · a) with v, a, j the first three derivatives), all
    brackets at once (about ten steps to 1e-16). Where the slope does not go from + to −
    over [lo, hi] (a maximum at a bracket end: an open curve's end or a join) the sampled
    ``guess`` is kept. (Quadratic Béziers never get here: :func:`_quadratic_located` has
    their maximum in closed form.)
    """
    a, b = lo.copy(), hi.copy()
    ga = ss.kappa_slope(segs, a)
    gb = ss.kappa_slope(segs, b)
    ok = (ga > 0.0) & (gb < 0.0)
    ga = np.where(ok, ga, 1.0)
    gb = np.where(ok, gb, -1.0)
    noise = ROOT_SLOPE * np.maximum(np.abs(ga), np.abs(gb))
    side = np.zeros(len(a))
    x_old = np.full(len(a), np.inf)
    x = 0.5 * (a + b)
    for _ in range(REFINE_STEPS):
        x = b - gb * (b - a) / (gb - ga)
        x = np.where((x > a) & (x < b), x, 0.5 * (a + b))
        gx = ss.kappa_slope(segs, x)
        pos = gx > 0.0
        # Illinois: halve the stale end's value when the same side moves twice
        gb = np.where(pos & (side > 0), 0.5 * gb, gb)
        ga = np.where(~pos & (side < 0), 0.5 * ga, ga)
        a, ga = np.where(pos, x, a), np.where(pos, gx, ga)
        b, gb = np.where(pos, b, x), np.where(pos, gb, gx)
        side = np.where(pos, 1.0, -1.0)
        if np.all((b - a <= 4e-16) | (np.abs(x - x_old) <= ROOT_STEP) | (np.abs(gx) <= noise) | ~ok):
            break
        x_old = x
    return np.where(ok, np.where(b - a <= 4e-16, 0.5 * (a + b), x), guess)


def find_peaks(
    ss: SegmentSet,
    closed: bool,
    points: FloatArray,
    seg_of_point: IntArray,
    t_of_point: FloatArray,
    samples: int,
    scale: float,
    tolerance: float,
    labels: IntArray,
) -> list[Peak]:
    """Local maxima of |κ| along the whole curve, located and matched to input points.

    Parameters
    ----------
    ss : SegmentSet
    closed : bool
    points : (n, 2) float64 array
        Input points (distinct).
    seg_of_point, t_of_point : (n,) arrays
        Where each input point lies; these parameters are sampled too.
    samples : int
        Uniform samples per segment.
    scale : float
        Bounding-box side: curvatures below ``FLAT_CURVATURE / scale`` are ignored and
        distances are reported relative to the diagonal.
    tolerance : float
        A peak within this relative distance of an input point belongs to that point.
    labels : (n,) int64 array
        The index reported for each point (its index in the caller's input).

    Returns
    -------
    list of Peak

    Notes
    -----
    |κ| is sampled at ``samples`` + 1 uniform parameters per segment plus every t_i; a
    sample above both neighbours (the sequence runs across joins, cyclically when closed;
    a join counts once, with the larger of its two sides) is refined to a root of the exact
    d|κ|/dt within its bracket, all candidates at once.
    """
    grid = np.linspace(0.0, 1.0, samples + 1)
    seg_of_point = np.ascontiguousarray(seg_of_point, np.int64)
    t_of_point = np.ascontiguousarray(t_of_point, np.float64)
    if ss.basis is None and ss.controls.shape[1] == 3:
        diag = scale * np.sqrt(2.0)
        cs, t_star, loc, kval, nearest, rel, dense = _quadratic_peaks(
            ss.controls, closed, seg_of_point, t_of_point, grid, FLAT_CURVATURE / scale, CONSTANT,
            np.ascontiguousarray(points, np.float64), diag, DENSE_NEAREST,
        )  # fmt: skip
        if not dense:
            from scipy.spatial import cKDTree

            d, nearest = cKDTree(points).query(loc)
            rel = d / diag
        return _peak_list(cs, t_star, loc, kval, nearest, rel, tolerance, labels)
    segs, ts = _sample_layout(len(ss), seg_of_point, t_of_point, grid)
    values = _abs_curvature(ss, segs, ts)
    cs, lo, hi, guess = _candidates(len(ss), closed, segs, ts, values, FLAT_CURVATURE / scale, CONSTANT)
    if cs.size == 0:
        return []
    return _located(ss, cs, lo, hi, guess, points, scale, tolerance, labels)


def _located(
    ss: SegmentSet, cs: IntArray, lo: FloatArray, hi: FloatArray, guess: FloatArray, points: FloatArray,
    scale: float, tolerance: float, labels: IntArray,
) -> list[Peak]:  # fmt: skip
    """The candidates (segments ``cs``, brackets [lo, hi]) refined, located and matched to points.

    Every segment kind but quadratic Béziers (those take :func:`_quadratic_peaks`).
    """
    t_star = _refine(ss, cs, lo, hi, guess)
    loc = ss.evaluate(cs, t_star)
    kval = ss.curvature(cs, t_star)
    kval = np.where(np.isfinite(kval), kval, np.sign(kval) * np.finfo(float).max)
    diag = scale * np.sqrt(2.0)
    if len(cs) * len(points) <= DENSE_NEAREST:
        gap = loc[:, None, :] - points[None, :, :]
        dist = np.hypot(gap[..., 0], gap[..., 1])  # (peaks, points)
        nearest = np.argmin(dist, axis=1)
        rel = dist[np.arange(len(cs)), nearest] / diag
    else:
        from scipy.spatial import cKDTree

        d, nearest = cKDTree(points).query(loc)
        rel = d / diag
    return _peak_list(cs, t_star, loc, kval, nearest, rel, tolerance, labels)


def _peak_list(
    cs: IntArray, t_star: FloatArray, loc: FloatArray, kval: FloatArray, nearest: IntArray, rel: FloatArray,
    tolerance: float, labels: IntArray,
) -> list[Peak]:  # fmt: skip
    """:class:`Peak` objects; a peak within ``tolerance`` (relative) of its nearest point is that point's."""
    owner = np.where(rel <= tolerance, labels[nearest], -1)
    return [
        Peak(u, (x, y), k, o if o >= 0 else None, r)
        for u, x, y, k, o, r in zip((cs + t_star).tolist(), loc[:, 0].tolist(), loc[:, 1].tolist(), kval.tolist(),
                                    owner.tolist(), rel.tolist(), strict=True)
    ]  # fmt: skip


@njit(cache=True, error_model="numpy")
def _quadratic_peaks(
    controls: FloatArray, closed: bool, seg_of_point: IntArray, t_of_point: FloatArray, grid: FloatArray,
    flat: float, constant: float, points: FloatArray, diag: float, dense_limit: int,
) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, IntArray, FloatArray, bool]:  # fmt: skip
    """:func:`find_peaks` for quadratic Béziers in one compiled pass (the same steps).

    Samples, |κ| (cusps as the largest float), candidates, the closed-form maxima, and up to
    ``dense_limit`` peak-point pairs each peak's nearest point by brute force (else
    ``nearest``/``rel`` are left for a k-d tree: the last value returned is False). Returns
    segments, t*, locations, signed κ, nearest point, relative distance, dense.
    """
    big = np.finfo(np.float64).max
    segs, ts = _sample_layout(controls.shape[0], seg_of_point, t_of_point, grid)
    values = _quadratic_abs_curvature(controls, segs, ts)
    cs, lo, hi, guess = _candidates(controls.shape[0], closed, segs, ts, values, flat, constant)
    t_star, loc, kval = _quadratic_located(controls, cs, lo, hi, guess)
    k = cs.shape[0]
    nearest = np.zeros(k, dtype=np.int64)
    rel = np.zeros(k)
    dense = k * points.shape[0] <= dense_limit
    for i in range(k):
        if not np.isfinite(kval[i]):
            kval[i] = big if kval[i] > 0.0 else -big
        if dense:
            best = np.inf
            for j in range(points.shape[0]):
                d = math.hypot(loc[i, 0] - points[j, 0], loc[i, 1] - points[j, 1])
                if d < best:
                    best = d
                    nearest[i] = j
            rel[i] = best / diag
    return cs, t_star, loc, kval, nearest, rel, dense


@njit(cache=True, error_model="numpy")
def _quadratic_located(
    controls: FloatArray, cs: IntArray, lo: FloatArray, hi: FloatArray, guess: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`_refine`'s closed form for quadratic Béziers, then point and curvature there.

    The maximum is where |v| is least, t* = (q0 − c)·A / |A|² with A = q0 − 2c + q2, kept
    if d|κ|/dt goes from + to − over [lo, hi] (:meth:`SegmentSet.kappa_slope`, whose jerk
    term is 0 here) and t* lies in it; else the sampled ``guess``.
    """
    k = cs.shape[0]
    t_star = np.empty(k)
    for i in range(k):
        s = cs[i]
        q0x, q0y = controls[s, 0, 0], controls[s, 0, 1]
        cx, cy = controls[s, 1, 0], controls[s, 1, 1]
        q2x, q2y = controls[s, 2, 0], controls[s, 2, 1]
        ax, ay = 2.0 * ((q2x - cx) - (cx - q0x)), 2.0 * ((q2y - cy) - (cy - q0y))
        slope = np.empty(2)
        for e in range(2):
            u = lo[i] if e == 0 else hi[i]
            vx = 2.0 * ((1.0 - u) * (cx - q0x) + u * (q2x - cx))
            vy = 2.0 * ((1.0 - u) * (cy - q0y) + u * (q2y - cy))
            va = vx * ay - vy * ax
            g = -3.0 * va * (vx * ax + vy * ay)
            slope[e] = (1.0 if va > 0.0 else (-1.0 if va < 0.0 else 0.0)) * g
        accx = q0x - 2.0 * cx + q2x
        accy = q0y - 2.0 * cy + q2y
        den = accx * accx + accy * accy
        t_star[i] = guess[i]
        if slope[0] > 0.0 and slope[1] < 0.0 and den > 0.0:
            star = ((q0x - cx) * accx + (q0y - cy) * accy) / den
            if lo[i] <= star <= hi[i]:
                t_star[i] = star
    der = poly_derivatives(controls, cs, t_star)
    loc = np.empty((k, 2))
    for i in range(k):
        loc[i, 0] = der[i, 0, 0]
        loc[i, 1] = der[i, 0, 1]
    kval = poly_curvature(controls, cs, t_star)
    return t_star, loc, kval


@njit(cache=True, error_model="numpy")
def _sample_layout(
    m: int, seg_of_point: IntArray, t_of_point: FloatArray, grid: FloatArray
) -> tuple[IntArray, FloatArray]:
    """:func:`find_peaks`'s samples as (segment, parameter) arrays ordered by segment.

    Per segment ``grid`` (sorted) and the points' parameters on it, merged in order, exact
    duplicates once: the points are ordered by (segment, t) once, not each segment sorted.
    """
    g = grid.shape[0]
    n = seg_of_point.shape[0]
    key = np.empty(n)
    for i in range(n):
        key[i] = 2.0 * seg_of_point[i] + t_of_point[i]  # t ∈ [0, 1]: segment first, then t
    order = np.argsort(key)
    segs = np.empty(m * g + n, dtype=np.int64)
    ts = np.empty(m * g + n)
    total = 0
    j = 0
    for s in range(m):
        while j < n and seg_of_point[order[j]] < s:
            j += 1
        a = 0
        first = total
        while True:
            if j < n and seg_of_point[order[j]] == s and (a >= g or t_of_point[order[j]] < grid[a]):
                v = t_of_point[order[j]]
                j += 1
            elif a < g:
                v = grid[a]
                a += 1
            else:
                break
            if total > first and v == ts[total - 1]:
                continue
            segs[total] = s
            ts[total] = v
            total += 1
    return segs[:total], ts[:total]


@njit(cache=True, error_model="numpy")
def _quadratic_abs_curvature(controls: FloatArray, segs: IntArray, ts: FloatArray) -> FloatArray:
    """|κ| of quadratic Béziers at (segment, t) samples, cusps as the largest float.

    For the candidates only (the peaks' values come from :func:`poly_curvature`): |v| as a
    square root and its cube as products, ~2x faster than hypot and a power, no derivative array.
    """
    big = np.finfo(np.float64).max
    k = segs.shape[0]
    out = np.empty(k)
    for i in range(k):
        s = segs[i]
        u = ts[i]
        ax = controls[s, 1, 0] - controls[s, 0, 0]
        ay = controls[s, 1, 1] - controls[s, 0, 1]
        bx = controls[s, 2, 0] - controls[s, 1, 0]
        by = controls[s, 2, 1] - controls[s, 1, 1]
        vx = 2.0 * ((1.0 - u) * ax + u * bx)
        vy = 2.0 * ((1.0 - u) * ay + u * by)
        num = vx * (2.0 * (by - ay)) - vy * (2.0 * (bx - ax))
        speed = math.sqrt(vx * vx + vy * vy)
        if num == 0.0:
            out[i] = 0.0
        elif speed > 0.0:
            out[i] = abs(num / (speed * speed * speed))
            if not math.isfinite(out[i]):
                out[i] = big
        else:
            out[i] = big
    return out


@njit(cache=True, error_model="numpy")
def _candidates(
    m: int, closed: bool, segs: IntArray, ts: FloatArray, values: FloatArray, flat: float, constant: float,
) -> tuple[IntArray, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """:func:`find_peaks`'s sampled maxima of |κ| (``values`` at the samples, not modified).

    A join counts once, with the larger side; a candidate is above its left and not below
    its right neighbour (cyclic when closed), above ``flat``, on a segment whose |κ| is not
    constant to ``constant``. Returns the candidates' segments, their brackets (the
    neighbouring samples' parameters on the same segment, else the segment's ends) and
    their sampled parameters.
    """
    total = values.shape[0]
    values = values.copy()
    keep = np.ones(total, dtype=np.bool_)
    for i in range(total - 1):
        if ts[i] == 1.0:
            values[i + 1] = max(values[i + 1], values[i])
            keep[i] = False
    if closed and total > 0:
        values[0] = max(values[0], values[total - 1])
        keep[total - 1] = False
    segs = segs[keep]
    ts = ts[keep]
    values = values[keep]
    n = values.shape[0]
    top = np.zeros(m)
    low = np.full(m, np.inf)
    for i in range(n):
        top[segs[i]] = max(top[segs[i]], values[i])
        low[segs[i]] = min(low[segs[i]], values[i])
    cs = np.empty(n, dtype=np.int64)
    lo = np.empty(n)
    hi = np.empty(n)
    guess = np.empty(n)
    found = 0
    for i in range(n):
        if closed:
            left = values[(i - 1) % n]
            right = values[(i + 1) % n]
        else:
            left = values[i - 1] if i > 0 else -1.0
            right = values[i + 1] if i + 1 < n else -1.0
        if not (values[i] > left and values[i] >= right and values[i] > flat):
            continue
        s = segs[i]
        if top[s] - low[s] <= constant * top[s]:
            continue
        p = (i - 1) % n
        q = (i + 1) % n
        a = ts[p] if segs[p] == s else 0.0
        a = 0.0 if ts[i] == 0.0 else min(a, ts[i])
        b = ts[q] if segs[q] == s else 1.0
        if b < ts[i]:
            b = 1.0
        cs[found] = s
        lo[found] = a
        hi[found] = b
        guess[found] = ts[i]
        found += 1
    return cs[:found], lo[:found], hi[:found], guess[:found]


def join_arrays(ss: SegmentSet, closed: bool, scale: float = 1.0) -> dict[str, npt.NDArray[np.generic]]:
    """Per join, as arrays: G1 angle, signed |κ| before and after, relative mismatch, flags.

    See :func:`measure_joins` (which packs them as :class:`solver.curve.Join`); keys
    ``angle``, ``k_end``, ``k_start``, ``mismatch``, ``location``, ``inflection``, ``straight``.
    """
    m = len(ss)
    count = max(m if closed else m - 1, 0)
    idx = np.arange(count)
    flat = FLAT_CURVATURE / scale
    if ss.basis is None and 2 <= ss.controls.shape[1] <= 4:
        angle, k_end, k_start, mismatch, infl, straight = _poly_joins(ss.controls, count, flat)
        return {"angle": angle, "k_end": k_end, "k_start": k_start, "mismatch": mismatch,
                "location": ss.controls[idx, -1], "inflection": infl, "straight": straight}  # fmt: skip
    nxt = (idx + 1) % max(m, 1)
    _, d_end, a_end, _ = ss.derivatives(idx, np.ones(count))
    _, d_start, a_start, _ = ss.derivatives(nxt, np.zeros(count))
    with np.errstate(divide="ignore", invalid="ignore"):
        k_end = _signed_curvature(d_end, a_end)
        k_start = _signed_curvature(d_start, a_start)
    angle = np.abs(np.arctan2(bezier.cross(d_end, d_start), np.sum(d_end * d_start, axis=1)))
    a, b = np.abs(k_end), np.abs(k_start)
    big = np.maximum(a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        mismatch = np.where(big > 0.0, np.abs(a - b) / big, 0.0)
    mismatch = np.where(np.isfinite(mismatch), mismatch, 1.0)
    return {
        "angle": angle, "k_end": k_end, "k_start": k_start, "mismatch": mismatch,
        "location": ss.controls[idx, -1], "inflection": k_end * k_start < 0.0,
        "straight": (np.minimum(a, b) <= flat) & (flat < big),
    }  # fmt: skip


@njit(cache=True, error_model="numpy")
def _poly_joins(controls: FloatArray, count: int, flat: float) -> tuple[npt.NDArray[np.generic], ...]:
    """:func:`join_arrays` for Bézier segments of degree 1–3, in one pass (same formulas)."""
    m = controls.shape[0]
    deg = controls.shape[1] - 1
    angle = np.empty(count)
    k_end = np.empty(count)
    k_start = np.empty(count)
    mismatch = np.empty(count)
    infl = np.empty(count, dtype=np.bool_)
    straight = np.empty(count, dtype=np.bool_)
    for j in range(count):
        a = controls[j]
        b = controls[(j + 1) % m]
        # end of a: v = deg (p_deg − p_{deg−1}), acc = deg (deg−1)(p_deg − 2 p_{deg−1} + p_{deg−2})
        vx, vy = deg * (a[deg, 0] - a[deg - 1, 0]), deg * (a[deg, 1] - a[deg - 1, 1])
        wx, wy = deg * (b[1, 0] - b[0, 0]), deg * (b[1, 1] - b[0, 1])
        ax = ay = bx = by = 0.0
        if deg >= 2:
            f = deg * (deg - 1)
            ax, ay = (
                f * (a[deg, 0] - 2 * a[deg - 1, 0] + a[deg - 2, 0]),
                f * (a[deg, 1] - 2 * a[deg - 1, 1] + a[deg - 2, 1]),
            )
            bx, by = f * (b[2, 0] - 2 * b[1, 0] + b[0, 0]), f * (b[2, 1] - 2 * b[1, 1] + b[0, 1])
        k_end[j] = _kappa(vx, vy, ax, ay)
        k_start[j] = _kappa(wx, wy, bx, by)
        angle[j] = abs(math.atan2(vx * wy - vy * wx, vx * wx + vy * wy))
        ka, kb = abs(k_end[j]), abs(k_start[j])
        big = max(ka, kb)
        mm = abs(ka - kb) / big if big > 0.0 else 0.0
        mismatch[j] = mm if math.isfinite(mm) else 1.0
        infl[j] = k_end[j] * k_start[j] < 0.0
        straight[j] = min(ka, kb) <= flat < big
    return angle, k_end, k_start, mismatch, infl, straight


@njit(cache=True, inline="always", error_model="numpy")
def _kappa(vx: float, vy: float, ax: float, ay: float) -> float:
    num = vx * ay - vy * ax
    if num == 0.0:
        return 0.0
    speed = math.hypot(vx, vy)
    return num / speed**3 if speed > 0.0 else math.copysign(math.inf, num)


def _signed_curvature(v: FloatArray, acc: FloatArray) -> FloatArray:
    """As :meth:`SegmentSet.curvature` from first and second derivatives."""
    num = bezier.cross(v, acc)
    speed = np.hypot(v[:, 0], v[:, 1])
    k = np.where(speed > 0.0, num / speed**3, np.copysign(np.inf, num))
    out: FloatArray = np.where(num == 0.0, 0.0, k)
    return out


def measure_joins(ss: SegmentSet, closed: bool, scale: float = 1.0) -> list[Join]:
    """G1 angle (radians), |κ| on both sides and their relative mismatch at every join.

    A join with one side straight (|κ| below ``FLAT_CURVATURE / scale``) is flagged
    ``straight``: a collinear run of input is straight and meets curved segments G1 only.
    """
    return joins_from(join_arrays(ss, closed, scale))


def joins_from(j: dict[str, npt.NDArray[np.generic]]) -> list[Join]:
    """:class:`solver.curve.Join` objects from :func:`join_arrays`."""
    loc = j["location"]
    return [
        Join(i, (x, y), g, ke, ks, mm, infl, st)  # index, location, g1_angle, κ before, after, mismatch, …
        for i, (x, y, g, ke, ks, mm, infl, st) in enumerate(zip(
            loc[:, 0].tolist(), loc[:, 1].tolist(), j["angle"].tolist(), j["k_end"].tolist(),
            j["k_start"].tolist(), j["mismatch"].tolist(), j["inflection"].tolist(), j["straight"].tolist(),
            strict=True))
    ]  # fmt: skip


def plateau_maxima(ss: SegmentSet, closed: bool, seg_of_point: IntArray) -> npt.NDArray[np.bool_]:
    """Per point: whether its segment is an arc of constant |κ| that no neighbour exceeds.

    Such a point is a weak local maximum of |κ| (a circle's points all are); the peak
    search, which looks for strict maxima, cannot see it.
    """
    m = len(ss)
    if ss.basis is None and 2 <= ss.controls.shape[1] <= 4:
        flat, top = _poly_flat(ss.controls, CONSTANT)
    else:
        grid = np.linspace(0.0, 1.0, 9)
        segs = np.arange(m)
        k = np.abs(ss.curvature(np.repeat(segs, 9), np.tile(grid, m))).reshape(m, 9)
        top = np.max(k, axis=1)
        flat = (np.ptp(k, axis=1) <= CONSTANT * top) & (top > 0.0)
    ok = flat.copy()
    for s in np.flatnonzero(flat):
        for nb, t in (((s - 1) % m, 0.99), ((s + 1) % m, 0.01)):
            if not closed and ((s == 0 and t == 0.99) or (s == m - 1 and t == 0.01)):
                continue  # an open curve's end has no neighbour
            near = float(np.abs(ss.curvature(np.array([nb]), np.array([t])))[0])
            if near > top[s] * (1.0 + CONSTANT):
                ok[s] = False
    out: npt.NDArray[np.bool_] = ok[seg_of_point]
    return out


@njit(cache=True, error_model="numpy")
def _poly_flat(controls: FloatArray, constant: float) -> tuple[npt.NDArray[np.bool_], FloatArray]:
    """:func:`plateau_maxima`'s flatness test for Bézier segments, compiled.

    |κ| at t = 0, 1/8, …, 1 varies by at most ``constant`` (relative) and is not 0; returns
    the flags and each segment's largest |κ|.
    """
    m = controls.shape[0]
    segs = np.empty(9 * m, dtype=np.int64)
    ts = np.empty(9 * m)
    for s in range(m):
        for j in range(9):
            segs[9 * s + j] = s
            ts[9 * s + j] = j / 8.0
    k = np.abs(poly_curvature(controls, segs, ts))
    flat = np.empty(m, dtype=np.bool_)
    top = np.empty(m)
    for s in range(m):
        hi = k[9 * s]
        lo = k[9 * s]
        for j in range(1, 9):
            hi = max(hi, k[9 * s + j])
            lo = min(lo, k[9 * s + j])
        top[s] = hi
        flat[s] = hi - lo <= constant * hi and hi > 0.0
    return flat, top


def point_reports(
    ss: SegmentSet,
    closed: bool,
    points: FloatArray,
    seg_of_point: IntArray,
    t_of_point: FloatArray,
    peaks: list[Peak],
    merged_source: IntArray,
    dropped: list[int],
    boundary: set[int],
    kept_input: IntArray,
) -> tuple[list[PointReport], FloatArray]:
    """Per input point: its segment and t, curvature, interpolation error, whether |κ| peaks there.

    ``points``, ``seg_of_point`` and ``t_of_point`` describe the distinct (merged) points;
    ``merged_source`` maps every input index to one of them, ``kept_input`` maps each of
    them back to the input index it kept, and ``boundary`` holds the distinct points whose
    t sits at a bound (boundary solutions, DESIGN.md §3.9).
    """
    on = ss.evaluate(seg_of_point, t_of_point)
    errors = np.hypot(*(on - points).T)
    kappa = ss.curvature(seg_of_point, t_of_point)
    peak_points = {p.point for p in peaks if p.point is not None}
    plateau = plateau_maxima(ss, closed, seg_of_point)
    dropped_set = set(dropped)
    big = float(np.finfo(float).max)
    # as Python values once (indexing numpy arrays element by element cost more than the rest)
    ts, ks, es = t_of_point.tolist(), kappa.tolist(), errors.tolist()
    segs, kept, flat = seg_of_point.tolist(), kept_input.tolist(), plateau.tolist()
    reports = []
    for i, j in enumerate(merged_source.tolist()):
        k = ks[j]
        reports.append(
            PointReport(  # index, segment, t, curvature, error, local_max, boundary, merged_into
                i,
                segs[j],
                ts[j],
                math.copysign(big, k) if math.isinf(k) else k,
                es[j],
                kept[j] in peak_points or flat[j],
                j in boundary,
                kept[j] if i in dropped_set else None,
            )
        )
    return reports, errors


#: Start of the note that reports maxima of |κ| away from the input points.
OFF_POINT_NOTE = "local maxima of |κ| are not at input points"


def off_point_notes(peaks: list[Peak]) -> list[str]:
    """The note naming how many |κ| maxima are off the input points (empty if none)."""
    off = sum(1 for p in peaks if p.point is None)
    return [f"{off} {OFF_POINT_NOTE} (see off_point_peaks)"] if off else []


def measure_curve(
    ss: SegmentSet,
    closed: bool,
    points: FloatArray,
    seg_of_point: IntArray,
    t_of_point: FloatArray,
    samples: int,
    peak_tolerance: float,
    *,
    corner_joins: frozenset[int] = frozenset(),
    boundary: frozenset[int] = frozenset(),
) -> dict[str, object]:
    """Every measured field of :class:`solver.curve.Diagnostics` for a curve assembled from parts.

    Used where a curve is built from separately solved pieces (corners, Hermite spans): the
    peaks, joins and per-point reports are measured on the joined segments, in input units;
    joins listed in ``corner_joins`` are flagged and left out of the G1/G2 maxima.
    """
    n = len(points)
    lo, hi = points.min(axis=0), points.max(axis=0)
    scale = float(np.max(hi - lo)) or 1.0
    labels = np.arange(n)
    peaks = find_peaks(ss, closed, points, seg_of_point, t_of_point, samples, scale, peak_tolerance, labels)
    joins = [jn._replace(corner=jn.index in corner_joins) for jn in measure_joins(ss, closed, scale)]
    reports, errors = point_reports(ss, closed, points, seg_of_point, t_of_point, peaks, labels, [], set(boundary),
                                    labels)  # fmt: skip
    smooth = [jn for jn in joins if not jn.corner]
    diag_len = float(np.hypot(*(hi - lo)))
    worst = float(errors.max()) if len(errors) else 0.0
    return {
        "max_interpolation_error": worst,
        "max_interpolation_error_relative": worst / diag_len if diag_len > 0 else 0.0,
        "max_g1_angle": max((jn.g1_angle for jn in smooth), default=0.0),
        "max_curvature_mismatch": max((jn.mismatch for jn in smooth if not jn.straight), default=0.0),
        "inflections": [jn.index for jn in smooth if jn.inflection],
        "straight_joins": [jn.index for jn in smooth if jn.straight],
        "boundary_points": sorted(boundary),
        "peaks": peaks,
        "off_point_peaks": [p for p in peaks if p.point is None],
        "joins": joins,
        "points": reports,
    }
