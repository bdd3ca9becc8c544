"""Fit a traced polyline with a κ-family curve through its salient points, with a fidelity guarantee.

Corners become corner points, the other salient points plain input points. After each
fit, the distance from every traced sample to the fitted curve is measured; in every span
between consecutive input points where it passes ``tolerance``, a point is inserted where
the curve strays most (moved to the sharpest traced sample within a pixel of it, so that
the inserted point is a curvature maximum of the trace as a κ-curve's points must be), and
the curve is refitted, until every span is within tolerance or ``max_rounds`` is reached.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

import solver
from solver.curve import Curve
from solver.points import FloatArray, IntArray
from solver.raster import polyline
from solver.raster.salient import CORNER, CURVATURE_MAX, ENDPOINT, Salient

#: Curve samples per pixel of length when measuring fidelity.
SAMPLES_PER_PX = 3.0


@dataclass(slots=True)
class FittedPath:
    """A fitted path: its curve, the traced samples' distances, and its salient points."""

    curve: Curve
    closed: bool
    index: IntArray  # sample index of every input point
    kind: list[str]
    score: FloatArray
    inserted: list[bool]
    rounds: int
    max_error: float
    mean_error: float
    within_tolerance: bool
    notes: list[str] = field(default_factory=list)


def sample_curve(curve: Curve) -> FloatArray:
    """Points along the curve, about ``SAMPLES_PER_PX`` per pixel of control-polygon length."""
    ctrl = curve.controls
    m = len(ctrl)
    length = float(np.hypot(*np.diff(ctrl, axis=1).reshape(-1, 2).T).sum())
    n = int(np.clip(length * SAMPLES_PER_PX, 8 * m, 200_000))
    u = np.linspace(0.0, m, n + 1)
    return curve.evaluate(u)


def distances(curve: Curve, pts: FloatArray) -> FloatArray:
    """Distance from each traced sample to the nearest sampled point of the curve."""
    tree = cKDTree(sample_curve(curve))
    d, _ = tree.query(pts)
    return np.asarray(d, dtype=np.float64)


def corner_position(
    pts: FloatArray, i: int, closed: bool, near: int, far: int, max_shift: float
) -> FloatArray:
    """The sharp corner behind a raster-rounded one: where the two sides' lines meet.

    Each side is the least-squares line through samples ``near``..``far`` away from ``i``;
    if they are nearly parallel or meet far from the trace, the traced sample is kept.
    """
    n = len(pts)
    lines = []
    for sign in (-1, 1):
        j = i + sign * np.arange(near, far + 1)
        if closed:
            j = j % n
        else:
            j = j[(j >= 0) & (j < n)]
        if len(j) < 3:
            return np.asarray(pts[i], dtype=np.float64)
        side = pts[j]
        centre = side.mean(axis=0)
        _, _, vt = np.linalg.svd(side - centre)
        lines.append((centre, vt[0]))
    (p0, d0), (p1, d1) = lines
    det = d0[0] * (-d1[1]) - d0[1] * (-d1[0])
    if abs(det) < np.sin(np.radians(10.0)):
        return np.asarray(pts[i], dtype=np.float64)
    rhs = p1 - p0
    s = (rhs[0] * (-d1[1]) - rhs[1] * (-d1[0])) / det
    hit = p0 + s * d0
    if np.hypot(*(hit - pts[i])) > max_shift:
        return np.asarray(pts[i], dtype=np.float64)
    return np.asarray(hit, dtype=np.float64)


def _initial(n: int, closed: bool, salient: Salient, spacing: float, max_gap_px: float) -> list[int]:
    idx = sorted({int(i) for i in salient.index})
    if not closed:
        idx = sorted({0, n - 1, *idx})
    if closed and len(idx) < 3:
        # too few features (a circle, an ellipse): start from evenly spaced samples
        start = idx[0] if idx else 0
        idx = sorted({*idx, *((start + np.arange(4) * n // 4) % n).tolist()})
    # no span longer than max_gap_px: long spans give the first fit nothing to hold on to
    if not np.isfinite(max_gap_px):
        return idx
    step = max(2, int(max_gap_px / spacing))
    out: list[int] = []
    ring = [*idx, idx[0] + n] if closed else idx
    for a, b in zip(ring[:-1], ring[1:], strict=True):
        out.append(a)
        k = (b - a) // step
        out.extend(a + (b - a) * j // (k + 1) for j in range(1, k + 1))
    if not closed:
        out.append(ring[-1])
    return sorted({i % n for i in out})


def fit_polyline(
    pts: FloatArray,
    closed: bool,
    salient: Salient,
    *,
    spacing: float,
    family: str = "kappa",
    family_options: dict[str, Any] | None = None,
    tolerance: float = 0.5,
    max_rounds: int = 12,
    sharpness: FloatArray | None = None,
    corner_zone: float = 3.0,
    max_corner_shift: float = 2.5,
) -> FittedPath:
    """Fit ``pts`` (uniform ``spacing``) through its salient points; see the module docstring."""
    n = len(pts)
    given = {
        int(i): (k, float(s)) for i, k, s in zip(salient.index, salient.kind, salient.score, strict=True)
    }
    perim = polyline.perimeter(pts, closed)
    idx = _initial(n, closed, salient, spacing, max_gap_px=max(perim / 4.0, 8.0) if closed else np.inf)
    if sharpness is None:
        sharpness = np.abs(polyline.curvature(pts, closed, 1.0 / spacing))
    snap = max(1, int(round(1.0 / spacing)))
    opts = dict(family_options or {})
    # corners: at the meeting point of their sides; the rounded trace next to them (within
    # ``corner_zone`` px) is left out of the tolerance check (not of the reported errors)
    zone = max(2, int(round(corner_zone / spacing)))
    at_corner = {
        int(i): corner_position(pts, int(i), closed, zone, 3 * zone, max_corner_shift)
        for i, k in zip(salient.index, salient.kind, strict=True) if k == CORNER
    }  # fmt: skip
    near_corner = np.zeros(n, bool)
    for i in at_corner:
        j = i + np.arange(-zone, zone + 1)
        near_corner[(j % n) if closed else j[(j >= 0) & (j < n)]] = True
    curve: Curve | None = None
    d = np.zeros(n)
    rounds = 0
    notes: list[str] = []
    previous = idx
    for rounds in range(1, max_rounds + 1):
        corners = [given.get(i, ("", 0.0))[0] == CORNER for i in idx]
        if not closed:
            corners[0] = corners[-1] = False
        kw = dict(opts)
        if any(corners):
            kw["corners"] = corners
        where = pts[idx].copy()
        for pos, i in enumerate(idx):
            if i in at_corner:
                where[pos] = at_corner[i]
        try:
            fitted = solver.fit(where, closed=closed, family=family, **kw)
        except solver.SolverError as exc:
            if curve is None:
                raise
            notes.append(f"refit {rounds} failed ({exc}); the previous fit is kept")
            idx = previous
            break
        curve = fitted
        d = distances(curve, pts)
        d_check = np.where(near_corner, 0.0, d)
        ring = [*idx, idx[0] + n] if closed else idx
        added: list[int] = []
        for a, b in zip(ring[:-1], ring[1:], strict=True):
            if b - a < 2:
                continue
            span = np.arange(a + 1, b) % n
            worst = int(np.argmax(d_check[span]))
            if d_check[span[worst]] <= tolerance:
                continue
            lo, hi = max(0, worst - snap), min(len(span), worst + snap + 1)
            added.append(int(span[lo + int(np.argmax(sharpness[span[lo:hi]]))]))
        if not added:
            break
        previous = idx
        idx = sorted({*idx, *added})
    assert curve is not None
    kinds, scores, inserted = [], [], []
    for pos, i in enumerate(idx):
        if i in given:
            k, s = given[i]
            kinds.append(k)
            scores.append(s)
            inserted.append(False)
        else:
            end = not closed and pos in (0, len(idx) - 1)
            kinds.append(ENDPOINT if end else CURVATURE_MAX)
            scores.append(1.0 if end else 0.0)
            inserted.append(not end)
    max_err = float(d.max()) if n else 0.0
    return FittedPath(
        curve=curve, closed=closed, index=np.asarray(idx, np.int64), kind=kinds,
        score=np.asarray(scores), inserted=inserted, rounds=rounds, max_error=max_err,
        mean_error=float(d.mean()) if n else 0.0, within_tolerance=max_err <= tolerance, notes=notes,
    )  # fmt: skip
