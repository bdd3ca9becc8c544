"""Point validation, duplicate merging and the unit-box frame: the solver's one entry check.

Every public entry calls :func:`as_points`; code below it trusts its output, as scipy's
``prepare_input`` does for its interpolators.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.errors import DegenerateCurveError, InvalidPointsError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
#: (n, 2) float64 array of (x, y) points.
Points = FloatArray

MIN_POINTS_OPEN = 2
MIN_POINTS_CLOSED = 3


def as_points(points: Any, closed: bool) -> Points:
    """Validate input points and return them as a fresh (n, 2) float64 array.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        The input points (x, y), in order.
    closed : bool
        Whether the curve is closed (then at least 3 points are needed, else 2).

    Returns
    -------
    points : (n, 2) float64 array

    Raises
    ------
    InvalidPointsError
        If ``points`` is not an (n, 2) array of finite real numbers, or has too few rows.
    """
    try:
        arr = np.array(points, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise InvalidPointsError(f'"points" must be an (n, 2) array of numbers: {exc}') from exc
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InvalidPointsError(f'"points" must have shape (n, 2), got {arr.shape}')
    bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
    if bad.size:
        raise InvalidPointsError(
            f'"points" must be finite; rows {bad[:10].tolist()} are not', indices=bad[:100].tolist()
        )
    need = MIN_POINTS_CLOSED if closed else MIN_POINTS_OPEN
    if arr.shape[0] < need:
        kind = "closed" if closed else "open"
        raise InvalidPointsError(f'a {kind} curve needs at least {need} "points", got {arr.shape[0]}')
    return arr


@dataclass(frozen=True, slots=True)
class Frame:
    """The similarity that maps input coordinates to the unit box: ``u = (p − center) / scale``.

    ``scale`` is the larger side of the bounding box, so normalised points lie in
    [−½, ½]²; every tolerance of the solver is relative to this box.
    """

    center: FloatArray
    scale: float

    @classmethod
    def of(cls, points: Points) -> Frame:
        """Return the frame of ``points`` (raises if all points coincide)."""
        lo = points.min(axis=0)
        hi = points.max(axis=0)
        scale = float(np.max(hi - lo))
        center = 0.5 * (lo + hi)
        if not scale > 0.0 or scale <= 4.0 * np.finfo(float).eps * float(np.max(np.abs(center))):
            raise DegenerateCurveError(
                'all "points" coincide: there is no curve to fit', indices=range(len(points))
            )
        return cls(center=center, scale=scale)

    def to_unit(self, p: FloatArray) -> FloatArray:
        """Map input coordinates into the unit box."""
        return (p - self.center) / self.scale

    def from_unit(self, u: FloatArray) -> FloatArray:
        """Map unit-box coordinates back to input coordinates."""
        return u * self.scale + self.center


@dataclass(frozen=True, slots=True)
class Merged:
    """Input points after consecutive duplicates were merged.

    Attributes
    ----------
    points : (m, 2) float64 array
        The distinct points, in order (for a closed curve the last is not the first).
    source : (n,) int64 array
        For each input point, the index of the merged point it became.
    dropped : list of int
        Input indices that were merged into their predecessor.
    """

    points: Points
    source: IntArray
    dropped: list[int]


def merge_duplicates(points: Points, closed: bool, tol: float) -> Merged:
    """Merge runs of consecutive points closer than ``tol`` (already in unit-box units).

    Parameters
    ----------
    points : (n, 2) float64 array
        Unit-box coordinates.
    closed : bool
        For a closed curve the last point is also compared with the first.
    tol : float
        Distance below which two neighbours are one point.

    Returns
    -------
    Merged

    Notes
    -----
    A repeated click or a closing point equal to the first one is no shape information:
    the first of a run is kept and the others map to it (``source``). What remains must
    still have enough points for the curve kind, else :class:`InvalidPointsError`.
    """
    n = len(points)
    gaps = np.hypot(*np.diff(points, axis=0).T)
    wrap = float(np.hypot(*(points[-1] - points[0]))) if closed else np.inf
    if n and bool(np.all(gaps > tol)) and wrap > tol:
        # no neighbour within tol (the usual case): every point is kept, as the loop below would
        need = MIN_POINTS_CLOSED if closed else MIN_POINTS_OPEN
        if n >= need:
            return Merged(points=points.copy(), source=np.arange(n, dtype=np.int64), dropped=[])
    keep = [0]
    source = np.zeros(n, dtype=np.int64)
    dropped: list[int] = []
    for i in range(1, n):
        if float(np.hypot(*(points[i] - points[keep[-1]]))) <= tol:
            dropped.append(i)
        else:
            keep.append(i)
        source[i] = len(keep) - 1
    if closed:
        while len(keep) > 1 and float(np.hypot(*(points[keep[-1]] - points[0]))) <= tol:
            last = keep.pop()
            for i in range(last, n):
                source[i] = 0
                if i not in dropped:
                    dropped.append(i)
    need = MIN_POINTS_CLOSED if closed else MIN_POINTS_OPEN
    if len(keep) < need:
        raise InvalidPointsError(
            f'after merging coincident neighbours only {len(keep)} distinct "points" remain; '
            f"a {'closed' if closed else 'open'} curve needs {need}",
            indices=sorted(dropped),
        )
    return Merged(points=points[keep].copy(), source=source, dropped=sorted(dropped))
