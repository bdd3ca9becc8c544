"""Evaluation of a curve's segments and their derivatives, whatever their kind.

Diagnostics, curve evaluation and export need the point and the first three derivatives
of a segment at a parameter. Polynomial Bézier segments (lines, quadratics, cubics) get
them from their hodographs (:mod:`solver.bezier`); rational and trigonometric segments
from the Taylor series of their basis (:mod:`solver.bases`). Both are exact.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver import bases, bezier
from solver.points import FloatArray, IntArray

#: Segment type names (JSON ``type``) of the three-point basis kinds that are not polynomial.
BASIS_TYPES = {bases.TRIG: "trig", bases.RATIONAL: "rational"}


@dataclass(frozen=True, slots=True)
class SegmentSet:
    """The segments of one curve.

    Attributes
    ----------
    controls : (m, k + 1, 2) float64 array
        Bézier control points, or (Q₀, c, Q₂) for a three-point basis.
    basis : int or None
        None for polynomial Bézier segments, else a basis kind of :mod:`solver.bases`.
    shapes : (m,) float64 array or None
        The basis shape parameter per segment (a, or the weight w).
    """

    controls: FloatArray
    basis: int | None = None
    shapes: FloatArray | None = None
    _hodographs: tuple[FloatArray, FloatArray, FloatArray] | None = field(
        default=None, init=False, repr=False
    )

    def __post_init__(self) -> None:
        if self.basis is None:  # hodograph control points, once for every evaluation
            n = len(self.controls)
            d1 = bezier.derivative(self.controls)
            d2 = bezier.derivative(d1) if d1.shape[1] > 1 else np.zeros((n, 0, 2))
            d3 = bezier.derivative(d2) if d2.shape[1] > 1 else np.zeros((n, 0, 2))
            object.__setattr__(self, "_hodographs", (d1, d2, d3))

    def __len__(self) -> int:
        return len(self.controls)

    def derivatives(
        self, segs: IntArray, t: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Point and first three derivatives of segments ``segs`` at ``t`` (both (k,)); each (k, 2)."""
        segs = np.asarray(segs, dtype=np.int64)
        t = np.asarray(t, dtype=np.float64)
        ctrl = self.controls[segs]
        if self._hodographs is not None and ctrl.shape[1] == 3:
            # quadratic Bézier (every κ segment): closed forms, no Bernstein loop
            q0, c, q2 = ctrl[:, 0], ctrl[:, 1], ctrl[:, 2]
            tt = t[:, None]
            s = 1.0 - tt
            a, b = c - q0, q2 - c
            point = q0 + tt * (2.0 * s * a + tt * (q2 - q0))
            return point, 2.0 * (s * a + tt * b), 2.0 * (b - a), np.zeros_like(point)
        if self._hodographs is not None:
            out = [bezier.evaluate_at(ctrl, t)]
            for d in self._hodographs:
                out.append(bezier.evaluate_at(d[segs], t) if d.shape[1] else np.zeros((len(segs), 2)))
            return out[0], out[1], out[2], out[3]
        assert self.shapes is not None and self.basis is not None
        b = bases.series_many(self.basis, t, self.shapes[segs])
        res = [np.einsum("kj,kjd->kd", b[:, :, order], ctrl) for order in range(4)]
        return res[0], res[1], res[2], res[3]

    def evaluate(self, segs: IntArray, t: FloatArray) -> FloatArray:
        """Points, shape (k, 2)."""
        return self.derivatives(segs, t)[0]

    def tangent(self, segs: IntArray, t: FloatArray) -> FloatArray:
        """First derivatives, shape (k, 2)."""
        return self.derivatives(segs, t)[1]

    def curvature(self, segs: IntArray, t: FloatArray) -> FloatArray:
        """Signed curvature (see :mod:`solver.bezier` for the sign), ±inf at a cusp, 0 when straight."""
        _, v, a, _ = self.derivatives(segs, t)
        num = bezier.cross(v, a)
        speed = np.hypot(v[:, 0], v[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            k = num / speed**3
        k = np.where(speed > 0.0, k, np.copysign(np.inf, num))
        return np.where(num == 0.0, 0.0, k)

    def kappa_slope(self, segs: IntArray, t: FloatArray) -> FloatArray:
        """Sign-carrying d|κ|/dt up to a positive factor: sign(κ)·((v × j)|v|² − 3(v × a)(v · a))."""
        _, v, a, j = self.derivatives(segs, t)
        va = bezier.cross(v, a)
        slope = bezier.cross(v, j) * np.sum(v * v, axis=1) - 3.0 * va * np.sum(v * a, axis=1)
        out: FloatArray = np.sign(va) * slope
        return out
