"""Curve -> cubic Béziers only (SVG ``C``, Lottie, Figma vector networks).

Polynomial segments convert exactly: a line to the cubic with inner points at its
thirds, a quadratic by degree elevation (c₁ = p₀ + ⅔(p₁ − p₀), c₂ = p₂ + ⅔(p₁ − p₂)),
a cubic as it is. Rational and trigonometric segments have no exact cubic form: each is
replaced by cubics through its own end points along its own end tangents (so G1 joins
stay exact; the tangent lengths by least squares, :func:`_hermite_fit`), split in halves of
the parameter until the distance between the cubic and the segment at equal parameters,
sampled, is below the tolerance; that distance bounds the Hausdorff distance, and its
maximum is reported.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from solver.points import FloatArray

if TYPE_CHECKING:
    from solver.curve import Curve

#: Default tolerance of the approximation, relative to the control-point box's larger side.
TOLERANCE = 1e-6
#: Samples per piece for the error estimate, and the deepest split.
SAMPLES = 33
MAX_DEPTH = 12


def _elevate(ctrl: FloatArray) -> FloatArray:
    """A line (2 points), quadratic (3) or cubic (4) as a cubic's 4 control points."""
    if len(ctrl) == 2:
        return np.array([ctrl[0], ctrl[0] + (ctrl[1] - ctrl[0]) / 3.0, ctrl[0] + 2.0 * (ctrl[1] - ctrl[0]) / 3.0,
                         ctrl[1]])  # fmt: skip
    if len(ctrl) == 3:
        return np.array([ctrl[0], ctrl[0] + 2.0 / 3.0 * (ctrl[1] - ctrl[0]), ctrl[2] + 2.0 / 3.0 * (ctrl[1] - ctrl[2]),
                         ctrl[2]])  # fmt: skip
    return ctrl.copy()


def _cubic_points(c: FloatArray, t: FloatArray) -> FloatArray:
    s = 1.0 - t
    out: FloatArray = (
        (s**3)[:, None] * c[0]
        + (3 * s * s * t)[:, None] * c[1]
        + (3 * s * t * t)[:, None] * c[2]
        + (t**3)[:, None] * c[3]
    )
    return out


def _hermite_fit(
    p0: FloatArray, v0: FloatArray, p1: FloatArray, v1: FloatArray, true: FloatArray, u: FloatArray
) -> tuple[FloatArray, float]:
    """The cubic from p0 to p1 along v0 and v1 nearest ``true`` (samples at ``u``), and its error.

    The Hermite interpolant has inner points p0 + v0 and p1 − v1; scaling them to p0 + α·v0
    and p1 − β·v1 keeps the ends and their tangent directions (G1 joins stay exact). The
    offsets at equal parameters are linear in (α, β): a 2 × 2 least-squares solve. The
    better of that and the plain interpolant (α = β = 1) is returned, so the fit is never
    worse than the interpolant; the error is the largest offset at the samples.
    """
    plain = np.array([p0, p0 + v0, p1 - v1, p1])
    best, err = plain, float(np.max(np.hypot(*(true - _cubic_points(plain, u)).T)))
    s = 1.0 - u
    base = np.array([p0, p0, p1, p1])
    rest = true - _cubic_points(base, u)
    ga = (3.0 * s * s * u)[:, None] * v0
    gb = (-3.0 * s * u * u)[:, None] * v1
    m = np.array([[np.sum(ga * ga), np.sum(ga * gb)], [np.sum(ga * gb), np.sum(gb * gb)]])
    rhs = np.array([np.sum(ga * rest), np.sum(gb * rest)])
    det = m[0, 0] * m[1, 1] - m[0, 1] ** 2
    if det > 1e-12 * max(m[0, 0] * m[1, 1], 1e-300):
        alpha = (rhs[0] * m[1, 1] - rhs[1] * m[0, 1]) / det
        beta = (rhs[1] * m[0, 0] - rhs[0] * m[0, 1]) / det
        if alpha > 0.0 and beta > 0.0 and np.isfinite(alpha) and np.isfinite(beta):
            cub = np.array([p0, p0 + alpha * v0, p1 - beta * v1, p1])
            e = float(np.max(np.hypot(*(true - _cubic_points(cub, u)).T)))
            if e < err:
                best, err = cub, e
    return best, err


def segment_cubics(curve: Curve, index: int, tolerance: float) -> tuple[list[FloatArray], float]:
    """Cubics (each (4, 2)) for segment ``index`` of ``curve`` and their achieved error."""
    kind = curve.kinds[index]
    ctrl = curve.controls[index]
    if kind == "line":
        return [_elevate(ctrl[[0, -1]])], 0.0
    if kind in ("quadratic", "cubic") or (kind == "rational" and curve.shapes is not None
                                          and curve.shapes[index] == 1.0):  # fmt: skip
        return [_elevate(ctrl)], 0.0
    ss = curve.segment_set
    out: list[FloatArray] = []
    worst = 0.0
    stack = [(0.0, 1.0, 0)]
    u = np.linspace(0.0, 1.0, SAMPLES)
    seg = np.full(SAMPLES, index)
    while stack:
        a, b, depth = stack.pop()
        # the samples include both ends: one evaluation gives the ends, their tangents and the rest
        pts, der, _, _ = ss.derivatives(seg, a + (b - a) * u)
        h = (b - a) / 3.0
        cub, err = _hermite_fit(pts[0], h * der[0], pts[-1], h * der[-1], pts, u)
        if err <= tolerance or depth >= MAX_DEPTH:
            out.append(cub)
            worst = max(worst, err)
        else:
            mid = 0.5 * (a + b)
            stack.append((mid, b, depth + 1))
            stack.append((a, mid, depth + 1))
    return out, worst


def default_tolerance(curve: Curve) -> float:
    """``TOLERANCE`` times the larger side of the curve's control-point box (input units)."""
    flat = curve.controls.reshape(-1, 2)
    return TOLERANCE * float(np.max(flat.max(axis=0) - flat.min(axis=0)) or 1.0)


def to_cubics(curve: Curve, tolerance: float | None = None) -> tuple[list[list[FloatArray]], float]:
    """Every segment of ``curve`` as cubics; returns per-segment lists and the largest error.

    ``tolerance`` is absolute (input units), by default :func:`default_tolerance`.
    """
    if tolerance is None:
        tolerance = default_tolerance(curve)
    pieces = []
    worst = 0.0
    for i in range(len(curve.controls)):
        cubics, err = segment_cubics(curve, i, tolerance)
        pieces.append(cubics)
        worst = max(worst, err)
    return pieces, worst
