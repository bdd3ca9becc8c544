"""Polylines sampled along a traced contour or centreline: resampling, smoothing, curvature.

A polyline is an (n, 2) float64 array of (x, y) image coordinates; ``closed`` means the last
point joins the first. Smoothing is Gaussian in arc length (scipy.ndimage, wrapped for
closed polylines, edge-held for open ones), so scales are in pixels, not in samples.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit
from scipy.ndimage import correlate1d, gaussian_filter1d

from solver.points import FloatArray


def arc_length(pts: FloatArray, closed: bool) -> FloatArray:
    """Cumulative arc length at each point (0 at the first); closed adds the closing chord."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    return s


def perimeter(pts: FloatArray, closed: bool) -> float:
    """Total length (closing chord included when closed)."""
    s = arc_length(pts, closed)
    return float(s[-1] + (np.hypot(*(pts[0] - pts[-1])) if closed else 0.0))


def resample(pts: FloatArray, closed: bool, spacing: float) -> FloatArray:
    """Points at uniform arc-length spacing (about ``spacing``), ends kept when open."""
    ring = np.vstack([pts, pts[:1]]) if closed else pts
    s = arc_length(ring, False)
    total = float(s[-1])
    if total <= 0.0:
        return pts[:1].copy()
    n = max(int(round(total / spacing)), 3 if closed else 1)
    if closed:
        u = np.linspace(0.0, total, n, endpoint=False)
    else:
        u = np.linspace(0.0, total, n + 1)
    keep = np.concatenate([[True], np.diff(s) > 0])
    x = np.interp(u, s[keep], ring[keep, 0])
    y = np.interp(u, s[keep], ring[keep, 1])
    return np.column_stack([x, y])


@lru_cache(maxsize=512)
def _kernel(sigma: float, order: int) -> FloatArray:
    """The correlation weights :func:`scipy.ndimage.gaussian_filter1d` uses for ``sigma``, ``order``.

    Read off as the filter's response to a unit impulse, which is its kernel exactly (each
    output is one weight times 1 plus zeros), so :func:`_gaussian` gives the same numbers bit
    for bit; scipy computes the kernel afresh on every call, which was half of a filter's
    cost on a traced path (~27 of ~90 µs; a path takes 15 filters or more).
    """
    radius = int(4.0 * float(sigma) + 0.5)
    impulse = np.zeros(2 * radius + 1)
    impulse[radius] = 1.0
    weights = np.asarray(gaussian_filter1d(impulse, sigma, order=order, mode="constant"), dtype=np.float64)
    out = np.ascontiguousarray(weights[::-1])
    out.flags.writeable = False
    return out


def _gaussian(pts: FloatArray, sigma: float, order: int, mode: str) -> FloatArray:
    """``gaussian_filter1d(pts, sigma, axis=0, order=order, mode=mode)`` with a cached kernel."""
    return np.asarray(correlate1d(pts, _kernel(float(sigma), order), axis=0, mode=mode), dtype=np.float64)


def smooth(pts: FloatArray, closed: bool, sigma_samples: float) -> FloatArray:
    """Gaussian smoothing of the coordinates with ``sigma_samples`` (in samples)."""
    if sigma_samples <= 0 or len(pts) < 3:
        return pts.copy()
    if closed:
        return _gaussian(pts, sigma_samples, 0, "wrap")
    # open: hold the ends (reflect about the end point keeps it in place, to first order)
    pad = int(np.ceil(4 * sigma_samples))
    pad = min(pad, len(pts) - 1)
    head = 2 * pts[0] - pts[pad:0:-1]
    tail = 2 * pts[-1] - pts[-2 : -pad - 2 : -1]
    ext = np.vstack([head, pts, tail])
    return _gaussian(ext, sigma_samples, 0, "nearest")[pad : pad + len(pts)]


def first_derivative(pts: FloatArray, closed: bool, sigma_samples: float) -> FloatArray:
    """First derivative (per sample) of the Gaussian-smoothed coordinates: the tangent."""
    mode = "wrap" if closed else "nearest"
    return _gaussian(pts, max(sigma_samples, 0.5), 1, mode)


def derivatives(pts: FloatArray, closed: bool, sigma_samples: float) -> tuple[FloatArray, FloatArray]:
    """First and second derivatives (per sample) of the Gaussian-smoothed coordinates."""
    mode = "wrap" if closed else "nearest"
    return first_derivative(pts, closed, sigma_samples), _gaussian(pts, max(sigma_samples, 0.5), 2, mode)


def curvature(pts: FloatArray, closed: bool, sigma_samples: float) -> FloatArray:
    """Signed curvature (1/px; positive turning from +x to +y) at a Gaussian scale."""
    d1, d2 = derivatives(pts, closed, sigma_samples)
    num = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    den = np.maximum(np.hypot(d1[:, 0], d1[:, 1]) ** 3, 1e-12)
    return np.asarray(num / den, dtype=np.float64)


def turning(pts: FloatArray, closed: bool, inner: int, outer: int | None = None) -> FloatArray:
    """Integrated turn (radians, signed) across each point: the tangent change over a window.

    The angle from the chord p[i - outer] → p[i - inner] to the chord p[i + inner] →
    p[i + outer] (``outer`` defaults to 2 * ``inner``; ``inner = 0`` uses the point itself).
    Skipping the middle makes the measure blind to how much a corner was rounded by the
    raster. Open polylines clip the window at the ends (turn 0 at the end points).
    """
    if outer is None:
        outer = 2 * inner
    n = len(pts)
    if closed and outer > n:
        idx = np.arange(n)
        a0, a1 = pts[(idx - outer) % n], pts[(idx - inner) % n]
        b0, b1 = pts[(idx + inner) % n], pts[(idx + outer) % n]
    else:
        # the samples ``outer`` either side padded on (wrapped, or the end repeated: an open
        # window clipped at the ends), so that each window end is a slice, not a gather
        if closed:
            ext = np.concatenate([pts[n - outer :], pts, pts[:outer]])
        else:
            ext = np.concatenate([np.repeat(pts[:1], outer, axis=0), pts, np.repeat(pts[-1:], outer, axis=0)])
        a0, a1 = ext[:n], ext[outer - inner : outer - inner + n]
        b0, b1 = ext[outer + inner : outer + inner + n], ext[2 * outer : 2 * outer + n]
    a = a1 - a0
    b = b1 - b0
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = (a * b).sum(axis=1)
    out = np.arctan2(cross, dot)
    if not closed:
        out[(np.hypot(a[:, 0], a[:, 1]) == 0) | (np.hypot(b[:, 0], b[:, 1]) == 0)] = 0.0
    return np.asarray(out, dtype=np.float64)


def signed_area(pts: FloatArray) -> float:
    """Shoelace area (positive when the ring turns from +x towards +y)."""
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def fit_line(pts: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least-squares line through ``pts``: its centroid and unit direction."""
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)  # not the N × N U: 6 ms at N = 400
    return np.asarray(centre, dtype=np.float64), np.asarray(vt[0], dtype=np.float64)


def crossing(p0: FloatArray, d0: FloatArray, p1: FloatArray, d1: FloatArray, min_angle_deg: float) -> FloatArray | None:
    """Where the lines p0 + s·d0 and p1 + u·d1 (unit directions) cross; None if nearly parallel."""
    det = d0[0] * (-d1[1]) - d0[1] * (-d1[0])
    if abs(det) < np.sin(np.radians(min_angle_deg)):
        return None
    rhs = p1 - p0
    s = (rhs[0] * (-d1[1]) - rhs[1] * (-d1[0])) / det
    return np.asarray(p0 + s * d0, dtype=np.float64)


def meet(a: FloatArray, b: FloatArray, min_angle_deg: float) -> FloatArray | None:
    """Where the least-squares lines through ``a`` and ``b`` cross (None if nearly parallel)."""
    (p0, d0), (p1, d1) = fit_line(a), fit_line(b)
    return crossing(p0, d0, p1, d1, min_angle_deg)


def straight_runs(
    pts: FloatArray, eps: float, min_samples: int
) -> list[tuple[int, int, FloatArray, FloatArray]]:
    """Maximal straight stretches of an open polyline: ``(first, last, centre, direction)`` each.

    Douglas–Peucker splitting (at the sample farthest from the chord, which keeps the splits
    balanced) until every stretch lies within ``eps`` of its chord; stretches of fewer than
    ``min_samples`` samples are dropped, and each kept one gets its least-squares line. An
    arc of radius R passes over length L only if its sagitta L²/8R is below ``eps``, so
    gentle curves stay curves.
    """
    out: list[tuple[int, int, FloatArray, FloatArray]] = []
    for lo, hi in _straight_spans(np.ascontiguousarray(pts, dtype=np.float64), eps, min_samples):
        centre, direction = fit_line(pts[lo : hi + 1])
        out.append((int(lo), int(hi), centre, direction))
    return sorted(out, key=lambda r: r[0])


def within_chord(pts: FloatArray, lo: int, hi: int, eps: float) -> bool:
    """Whether ``pts[lo : hi + 1]`` lie within ``eps`` of the chord ``pts[lo]`` → ``pts[hi]`` (the splitting's test)."""
    return bool(_chord_offset(np.ascontiguousarray(pts, dtype=np.float64), lo, hi)[0] <= eps)


@njit(cache=True)
def _chord_offset(pts: FloatArray, lo: int, hi: int) -> tuple[float, int]:
    """The largest distance of ``pts[lo : hi + 1]`` from the chord ``pts[lo]`` → ``pts[hi]``, and where (from ``lo``)."""
    cx = pts[hi, 0] - pts[lo, 0]
    cy = pts[hi, 1] - pts[lo, 1]
    length = np.hypot(cx, cy)
    k = 0
    worst = -1.0
    for j in range(hi - lo + 1):
        rx = pts[lo + j, 0] - pts[lo, 0]
        ry = pts[lo + j, 1] - pts[lo, 1]
        off = abs(rx * cy - ry * cx) / length if length > 0.0 else np.hypot(rx, ry)
        if off > worst:
            worst = off
            k = j
    return worst, k


@njit(cache=True)
def _straight_spans(pts: FloatArray, eps: float, min_samples: int) -> list[tuple[int, int]]:
    """The splitting of :func:`straight_runs`, compiled: its (first, last) stretches, in the order found."""
    out = [(0, 0)]
    out.pop()
    todo = [(0, pts.shape[0] - 1)]
    while todo:
        lo, hi = todo.pop()
        if hi - lo + 1 < min_samples:
            continue
        worst, k = _chord_offset(pts, lo, hi)
        if worst <= eps:
            out.append((lo, hi))
            continue
        todo.append((lo, lo + k))
        todo.append((lo + k, hi))
    return out


def project(pts: FloatArray, centre: FloatArray, direction: FloatArray) -> FloatArray:
    """Orthogonal projections of ``pts`` onto the line through ``centre`` along unit ``direction``."""
    along = (pts - centre) @ direction
    return np.asarray(centre + along[:, None] * direction, dtype=np.float64)
