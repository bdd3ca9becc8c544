"""The result of a fit: segments, evaluation, curvature, diagnostics and a warm-start state.

Conventions
-----------
- Coordinates are (x, y) in the caller's units, as given (kcurve never flips y).
- A curve of m segments has the global parameter u ∈ [0, m]: segment ``floor(u)`` at local
  t = u − floor(u) (u = m is the end of the last segment).
- Signed curvature is positive for a counter-clockwise turn in a right-handed (y up)
  frame, so clockwise on a y-down screen (see :mod:`solver.bezier`).
- Open curves: segment i belongs to interior point i + 1 (point 0 and the last point are
  the ends). Closed curves: segment i belongs to point i.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from solver.points import FloatArray, IntArray
from solver.segments import SegmentSet


@dataclass(frozen=True, slots=True)
class CurveState:
    """Warm-start state: the unknowns of a converged (or last) solve, in input coordinates.

    Attributes
    ----------
    closed : bool
    controls : (n, 2) float64 array
        Middle control points c_i.
    ratios : (n,) float64 array
        Join ratios λ_i.
    parameters : (n,) float64 array
        Point parameters t_i.
    """

    closed: bool
    controls: FloatArray
    ratios: FloatArray
    parameters: FloatArray

    def to_json(self) -> dict[str, Any]:
        """Plain JSON-ready form (what the HTTP API returns and accepts)."""
        return {
            "version": 1,
            "closed": self.closed,
            "controls": self.controls.tolist(),
            "ratios": self.ratios.tolist(),
            "parameters": self.parameters.tolist(),
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> CurveState:
        """Inverse of :meth:`to_json`; shapes and values are checked by ``fit``."""
        return cls(
            closed=bool(data["closed"]),
            controls=np.asarray(data["controls"], dtype=np.float64).reshape(-1, 2),
            ratios=np.asarray(data["ratios"], dtype=np.float64).ravel(),
            parameters=np.asarray(data["parameters"], dtype=np.float64).ravel(),
        )


class Peak(NamedTuple):
    """A local maximum of |κ| found on the returned curve by dense sampling.

    Peak, Join and PointReport are named tuples: immutable, and built in half the time of a
    frozen dataclass (a 20-point answer makes ~60 of them).
    """

    u: float
    location: tuple[float, float]
    curvature: float
    point: int | None
    distance: float


class Join(NamedTuple):
    """Continuity measured at the join between segment ``index`` and the next one."""

    index: int  # type: ignore[assignment]  # the field shadows tuple.index, by design
    location: tuple[float, float]
    g1_angle: float
    curvature_before: float
    curvature_after: float
    mismatch: float
    inflection: bool
    straight: bool
    corner: bool = False


class PointReport(NamedTuple):
    """What the returned curve does at one input point."""

    index: int  # type: ignore[assignment]  # the field shadows tuple.index, by design
    segment: int
    t: float
    curvature: float
    error: float
    local_max: bool
    boundary: bool
    merged_into: int | None


@dataclass(frozen=True, slots=True)
class Diagnostics:
    """How the solve went and what the returned curve provably satisfies.

    Residuals are those of the solved conditions, in unit-box units: ``interpolation``
    (max |c_i(t_i) − P_i|), ``vertex`` (max |t_i − clip(t̃_i, 0, 1)|, t̃_i the vertex
    parameter of eq. 4.5) and ``curvature`` (max relative |κ| mismatch at joins).
    Everything else is measured on the returned segments in input units.
    ``max_curvature_mismatch`` covers the curved joins; ``straight_joins`` are the ends of
    straight stretches (collinear input), where |κ| steps from 0 and the join is G1 only.
    """

    converged: bool
    status: str
    iterations: int
    plain_iterations: int
    newton_iterations: int
    residuals: dict[str, float]
    max_interpolation_error: float
    max_interpolation_error_relative: float
    max_g1_angle: float
    max_curvature_mismatch: float
    inflections: list[int]
    straight_joins: list[int]
    boundary_points: list[int]
    peaks: list[Peak]
    off_point_peaks: list[Peak]
    joins: list[Join]
    points: list[PointReport]
    merged: list[int]
    warm_start: str
    straight: bool = False
    notes: list[str] = field(default_factory=list)
    corners: list[int] = field(default_factory=list)
    tension_scale: float = 1.0


@dataclass(frozen=True, slots=True)
class Curve:
    """A fitted piecewise Bézier curve.

    Attributes
    ----------
    controls : (m, k + 1, 2) float64 array
        Control points of the m segments, in input coordinates.
    kinds : tuple of str
        ``"quadratic"`` or ``"line"`` per segment.
    closed : bool
    family : str
    points : (n, 2) float64 array
        The input points, as given.
    segment_of_point : (n,) int64 array
        Segment through each input point (−1 for the ends of an open curve is not used:
        ends map to the first and last segment).
    t_of_point : (n,) float64 array
        Local parameter of each input point on its segment.
    diagnostics : Diagnostics
    state : CurveState or None
        Warm start for the next solve (None for closed-form curves: lines, straight input).
    basis : int or None
        For rational and trigonometric segments, their basis kind (:mod:`solver.bases`);
        ``controls`` are then (Q₀, c, Q₂) per segment. None for polynomial Bézier segments.
    shapes : (m,) float64 array or None
        The weight w (rational) or a (trigonometric, εκ cubic) of each segment.
    """

    controls: FloatArray
    kinds: tuple[str, ...]
    closed: bool
    family: str
    points: FloatArray
    segment_of_point: IntArray
    t_of_point: FloatArray
    diagnostics: Diagnostics
    state: CurveState | None
    basis: int | None = None
    shapes: FloatArray | None = None

    @property
    def segment_set(self) -> SegmentSet:
        """The segments as a :class:`solver.segments.SegmentSet` (evaluation, derivatives)."""
        return SegmentSet(self.controls, self.basis, self.shapes if self.basis is not None else None)

    @property
    def segments(self) -> list[dict[str, Any]]:
        """Segments as ``{"type", "points", ...}`` dicts (lines carry their two end points).

        Rational segments add ``weight``; trigonometric ones and εκ cubics add ``a``.
        """
        out = []
        rows = self.controls.tolist()  # one conversion, not one per segment (~4 µs each)
        for i, (kind, pts) in enumerate(zip(self.kinds, rows, strict=True)):
            seg: dict[str, Any] = {"type": kind, "points": [pts[0], pts[-1]] if kind == "line" else pts}
            if self.shapes is not None and kind in ("rational", "trig", "cubic"):
                seg["weight" if kind == "rational" else "a"] = float(self.shapes[i])
            out.append(seg)
        return out

    def _split(self, u: FloatArray) -> tuple[IntArray, FloatArray]:
        m = len(self.controls)
        u = np.asarray(u, dtype=np.float64)
        if not np.all(np.isfinite(u)) or np.any(u < 0.0) or np.any(u > m):
            raise ValueError(f'"u" must lie in [0, {m}]')
        seg = np.minimum(np.floor(u).astype(np.int64), m - 1)
        return seg, u - seg

    def evaluate(self, u: Any) -> FloatArray:
        """Points at global parameters ``u`` ∈ [0, m]; shape ``u.shape + (2,)``."""
        seg, t = self._split(u)
        pts = self.segment_set.evaluate(seg.ravel(), t.ravel())
        return pts.reshape(*np.shape(u), 2)

    def curvature(self, u: Any) -> FloatArray:
        """Signed curvature at global parameters ``u`` (1 / input units)."""
        seg, t = self._split(u)
        k = self.segment_set.curvature(seg.ravel(), t.ravel())
        return k.reshape(np.shape(u))

    def to_json(self, output: str = "native") -> dict[str, Any]:
        """JSON-ready dict: segments, svg, diagnostics, state (see ``api/openapi.yaml``).

        ``output="cubic"``: every segment as cubic Béziers (:mod:`solver.export.cubic`).
        """
        from solver.export.json import curve_to_json

        return curve_to_json(self, output)

    def to_svg(self, document: bool = True) -> str:
        """SVG document (or only the path data with ``document=False``)."""
        from solver.export.svg import path_data, svg_document

        return svg_document(self) if document else path_data(self)
