"""Evaluation of a curve's segments and their derivatives, whatever their kind.

Diagnostics, curve evaluation and export need the point and the first three derivatives
of a segment at a parameter. Polynomial Bézier segments (lines, quadratics, cubics) get
them from their hodographs (:mod:`solver.bezier`); rational and trigonometric segments
from the Taylor series of their basis (:mod:`solver.bases`). Both are exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from solver import bases, bezier
from solver.points import FloatArray, IntArray

#: Segment type names (JSON ``type``) of the three-point basis kinds that are not polynomial.
BASIS_TYPES = {bases.TRIG: "trig", bases.RATIONAL: "rational"}


@njit(cache=True, error_model="numpy")
def basis_derivatives(kind: int, controls: FloatArray, shapes: FloatArray, segs: IntArray, t: FloatArray) -> FloatArray:
    """Point and first three derivatives of three-point basis segments, shape (k, 4, 2).

    Σ_j b_j⁽ᵒ⁾(t; s)·P_j per sample (:func:`solver.bases.series`), summed j = 0, 1, 2 in that
    order as numpy's einsum did (the same numbers), in one compiled pass.
    """
    k = segs.shape[0]
    out = np.empty((k, 4, 2))
    buf = np.empty((3, bases.ORDER))
    for i in range(k):
        sg = segs[i]
        bases.series(kind, t[i], shapes[sg], buf)
        for o in range(4):
            for d in range(2):
                out[i, o, d] = (buf[0, o] * controls[sg, 0, d] + buf[1, o] * controls[sg, 1, d]) \
                    + buf[2, o] * controls[sg, 2, d]
    return out


@njit(cache=True, error_model="numpy")
def poly_derivatives(controls: FloatArray, segs: IntArray, t: FloatArray) -> FloatArray:
    """Point and first three derivatives of Bézier segments of degree 1–3, shape (k, 4, 2).

    One pass per sample in closed form (Horner on the power basis of the segment), for the
    diagnostics' many small evaluations where numpy's per-call cost dominated.
    """
    k = segs.shape[0]
    deg = controls.shape[1] - 1
    out = np.zeros((k, 4, 2))
    for i in range(k):
        s = segs[i]
        u = t[i]
        for d in range(2):
            p0 = controls[s, 0, d]
            p1 = controls[s, 1, d]
            if deg == 1:
                out[i, 0, d] = p0 + u * (p1 - p0)
                out[i, 1, d] = p1 - p0
            elif deg == 2:
                p2 = controls[s, 2, d]
                a = p1 - p0
                b = p2 - p1
                out[i, 0, d] = p0 + u * (2.0 * (1.0 - u) * a + u * (p2 - p0))
                out[i, 1, d] = 2.0 * ((1.0 - u) * a + u * b)
                out[i, 2, d] = 2.0 * (b - a)
            else:
                p2 = controls[s, 2, d]
                p3 = controls[s, 3, d]
                # power basis: p(u) = p0 + c1 u + c2 u² + c3 u³
                c1 = 3.0 * (p1 - p0)
                c2 = 3.0 * (p2 - 2.0 * p1 + p0)
                c3 = p3 - 3.0 * p2 + 3.0 * p1 - p0
                out[i, 0, d] = p0 + u * (c1 + u * (c2 + u * c3))
                out[i, 1, d] = c1 + u * (2.0 * c2 + 3.0 * u * c3)
                out[i, 2, d] = 2.0 * c2 + 6.0 * u * c3
                out[i, 3, d] = 6.0 * c3
    return out


@njit(cache=True, error_model="numpy")
def poly_curvature(controls: FloatArray, segs: IntArray, t: FloatArray) -> FloatArray:
    """Signed curvature of Bézier segments (as :meth:`SegmentSet.curvature`), shape (k,)."""
    der = poly_derivatives(controls, segs, t)
    k = segs.shape[0]
    out = np.empty(k)
    for i in range(k):
        vx, vy = der[i, 1, 0], der[i, 1, 1]
        num = vx * der[i, 2, 1] - vy * der[i, 2, 0]
        speed = math.hypot(vx, vy)
        if num == 0.0:
            out[i] = 0.0
        elif speed > 0.0:
            out[i] = num / speed**3
        else:
            out[i] = math.copysign(math.inf, num)
    return out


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
        object.__setattr__(self, "controls", np.ascontiguousarray(self.controls, dtype=np.float64))
        if self.basis is None and not 2 <= self.controls.shape[1] <= 4:
            # degree > 3: hodograph control points, once for every evaluation (degrees 1–3
            # are evaluated in closed form by poly_derivatives)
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
        segs = np.ascontiguousarray(segs, dtype=np.int64)
        t = np.ascontiguousarray(t, dtype=np.float64)
        if self.basis is None and 2 <= self.controls.shape[1] <= 4:
            der = poly_derivatives(self.controls, segs, t)
            return der[:, 0], der[:, 1], der[:, 2], der[:, 3]
        if self._hodographs is not None:
            ctrl = self.controls[segs]
            out = [bezier.evaluate_at(ctrl, t)]
            for d in self._hodographs:
                out.append(bezier.evaluate_at(d[segs], t) if d.shape[1] else np.zeros((len(segs), 2)))
            return out[0], out[1], out[2], out[3]
        assert self.shapes is not None and self.basis is not None
        der = basis_derivatives(self.basis, self.controls, self.shapes, segs, t)
        return der[:, 0], der[:, 1], der[:, 2], der[:, 3]

    def evaluate(self, segs: IntArray, t: FloatArray) -> FloatArray:
        """Points, shape (k, 2)."""
        return self.derivatives(segs, t)[0]

    def tangent(self, segs: IntArray, t: FloatArray) -> FloatArray:
        """First derivatives, shape (k, 2)."""
        return self.derivatives(segs, t)[1]

    def curvature(self, segs: IntArray, t: FloatArray) -> FloatArray:
        """Signed curvature (see :mod:`solver.bezier` for the sign), ±inf at a cusp, 0 when straight."""
        if self.basis is None and 2 <= self.controls.shape[1] <= 4:
            out: FloatArray = poly_curvature(
                self.controls,
                np.ascontiguousarray(segs, dtype=np.int64),
                np.ascontiguousarray(t, dtype=np.float64),
            )
            return out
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
