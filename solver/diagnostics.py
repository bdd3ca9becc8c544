"""Diagnostics measured on the returned segments: interpolation, curvature peaks, joins.

Nothing here trusts the solver: the curve is re-evaluated from its control points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver import bezier
from solver.curve import Join, Peak, PointReport
from solver.points import FloatArray, IntArray

#: Golden-section steps used to locate a sampled |κ| maximum (shrinks the bracket by 0.618ⁿ).
REFINE_STEPS = 60
#: |κ| below this (in 1 / bounding-box side) counts as straight: no peak is sought there.
FLAT_CURVATURE = 1e-9


@dataclass(frozen=True, slots=True)
class Measured:
    """Measured properties, before they are packed into :class:`solver.curve.Diagnostics`."""

    errors: FloatArray
    curvature_at_points: FloatArray
    peaks: list[Peak]
    joins: list[Join]


def _abs_curvature(controls: FloatArray, seg: int, t: FloatArray) -> FloatArray:
    return np.abs(bezier.curvature(controls[seg : seg + 1], np.atleast_1d(t)[None, :])[0])


def _refine(controls: FloatArray, seg: int, lo: float, hi: float) -> float:
    """Golden-section search for the maximum of |κ| on segment ``seg`` over [lo, hi]."""
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    a, b = lo, hi
    x1 = b - g * (b - a)
    x2 = a + g * (b - a)
    f = _abs_curvature(controls, seg, np.array([x1, x2]))
    f1, f2 = f[0], f[1]
    for _ in range(REFINE_STEPS):
        if b - a <= 1e-15:
            break
        if f1 < f2:
            a, x1, f1 = x1, x2, f2
            x2 = a + g * (b - a)
            f2 = _abs_curvature(controls, seg, np.array([x2]))[0]
        else:
            b, x2, f2 = x2, x1, f1
            x1 = b - g * (b - a)
            f1 = _abs_curvature(controls, seg, np.array([x1]))[0]
    return 0.5 * (a + b)


def find_peaks(
    controls: FloatArray,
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
    controls : (m, k + 1, 2) float64 array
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
    sample above both neighbours (the sequence runs across joins, cyclically when closed)
    is refined by golden-section search within its bracket.
    """
    m = len(controls)
    seg_list: list[int] = []
    t_list: list[float] = []
    for s in range(m):
        ts = np.linspace(0.0, 1.0, samples + 1)
        extra = t_of_point[seg_of_point == s]
        ts = np.unique(np.concatenate([ts, extra]))
        seg_list.extend([s] * len(ts))
        t_list.extend(ts.tolist())
    segs = np.array(seg_list)
    ts_all = np.array(t_list)
    values = np.abs(bezier.curvature(controls[segs], ts_all[:, None])[:, 0])
    values = np.where(np.isfinite(values), values, np.finfo(float).max)
    # one sample per join: the larger of the two sides
    keep = np.ones(len(segs), dtype=bool)
    for i in range(1, len(segs)):
        if segs[i] != segs[i - 1] and ts_all[i] == 0.0 and ts_all[i - 1] == 1.0:
            values[i] = max(values[i], values[i - 1])
            keep[i - 1] = False
    if closed:
        values[0] = max(values[0], values[-1])
        keep[-1] = False
    segs, ts_all, values = segs[keep], ts_all[keep], values[keep]
    n = len(values)
    diag = scale * np.sqrt(2.0)
    flat = FLAT_CURVATURE / scale
    peaks: list[Peak] = []
    for i in range(n):
        if values[i] <= flat:
            continue
        left = values[i - 1] if (closed or i > 0) else -1.0
        right = values[(i + 1) % n] if (closed or i < n - 1) else -1.0
        if not (values[i] > left and values[i] >= right):
            continue
        s = int(segs[i])
        lo = ts_all[i - 1] if i > 0 and segs[i - 1] == s else 0.0
        hi = ts_all[i + 1] if i + 1 < n and segs[i + 1] == s else 1.0
        t_star = _refine(controls, s, lo, hi) if hi > lo else float(ts_all[i])
        if _abs_curvature(controls, s, np.array([t_star]))[0] < values[i]:
            t_star = float(ts_all[i])
        loc = bezier.evaluate(controls[s : s + 1], np.array([[t_star]]))[0, 0]
        kval = float(bezier.curvature(controls[s : s + 1], np.array([[t_star]]))[0, 0])
        dist = np.hypot(*(points - loc).T)
        j = int(np.argmin(dist))
        rel = float(dist[j] / diag)
        peaks.append(
            Peak(
                u=s + t_star,
                location=(float(loc[0]), float(loc[1])),
                curvature=kval if np.isfinite(kval) else float(np.sign(kval) * np.finfo(float).max),
                point=int(labels[j]) if rel <= tolerance else None,
                distance=rel,
            )
        )
    return peaks


def measure_joins(controls: FloatArray, closed: bool) -> list[Join]:
    """G1 angle (radians), |κ| on both sides and their relative mismatch at every join."""
    m = len(controls)
    count = m if closed else m - 1
    if count <= 0:
        return []
    idx = np.arange(count)
    nxt = (idx + 1) % m
    d_end = bezier.tangent(controls[idx], np.ones((count, 1)))[:, 0]
    d_start = bezier.tangent(controls[nxt], np.zeros((count, 1)))[:, 0]
    k_end = bezier.curvature(controls[idx], np.ones((count, 1)))[:, 0]
    k_start = bezier.curvature(controls[nxt], np.zeros((count, 1)))[:, 0]
    angle = np.abs(np.arctan2(bezier.cross(d_end, d_start), np.sum(d_end * d_start, axis=1)))
    a, b = np.abs(k_end), np.abs(k_start)
    big = np.maximum(a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        mismatch = np.where(big > 0.0, np.abs(a - b) / big, 0.0)
    mismatch = np.where(np.isfinite(mismatch), mismatch, 1.0)
    loc = controls[idx, -1]
    joins = []
    for j in range(count):
        infl = bool(k_end[j] * k_start[j] < 0.0)
        joins.append(
            Join(
                index=int(j),
                location=(float(loc[j, 0]), float(loc[j, 1])),
                g1_angle=float(angle[j]),
                curvature_before=float(k_end[j]),
                curvature_after=float(k_start[j]),
                mismatch=float(mismatch[j]),
                inflection=infl,
            )
        )
    return joins


def point_reports(
    controls: FloatArray,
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
    on = bezier.evaluate(controls[seg_of_point], t_of_point[:, None])[:, 0]
    errors = np.hypot(*(on - points).T)
    kappa = bezier.curvature(controls[seg_of_point], t_of_point[:, None])[:, 0]
    peak_points = {p.point for p in peaks if p.point is not None}
    dropped_set = set(dropped)
    reports = []
    for i, j in enumerate(merged_source.tolist()):
        t = float(t_of_point[j])
        k = float(kappa[j])
        reports.append(
            PointReport(
                index=i,
                segment=int(seg_of_point[j]),
                t=t,
                curvature=k if np.isfinite(k) else float(np.sign(k) * np.finfo(float).max),
                error=float(errors[j]),
                local_max=int(kept_input[j]) in peak_points,
                boundary=j in boundary,
                merged_into=int(kept_input[j]) if i in dropped_set else None,
            )
        )
    return reports, errors
