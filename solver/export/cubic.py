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
#: Reparametrization rounds of each cubic's fit (:func:`_hermite_fit`).
REPARAMETRIZE = 4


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


def _lengths(p0: FloatArray, v0: FloatArray, p1: FloatArray, v1: FloatArray, true: FloatArray,
             u: FloatArray) -> FloatArray | None:  # fmt: skip
    """The cubic p0, p0 + α·v0, p1 − β·v1, p1 nearest ``true`` at parameters ``u`` (α, β > 0), or None."""
    s = 1.0 - u
    rest = true - ((s**3 + 3.0 * s * s * u)[:, None] * p0 + (3.0 * s * u * u + u**3)[:, None] * p1)
    ga = (3.0 * s * s * u)[:, None] * v0
    gb = (-3.0 * s * u * u)[:, None] * v1
    aa, ab, bb = float(np.sum(ga * ga)), float(np.sum(ga * gb)), float(np.sum(gb * gb))
    ra, rb = float(np.sum(ga * rest)), float(np.sum(gb * rest))
    det = aa * bb - ab * ab
    if not det > 1e-12 * max(aa * bb, 1e-300):
        return None
    alpha, beta = (ra * bb - rb * ab) / det, (rb * aa - ra * ab) / det
    if not (alpha > 0.0 and beta > 0.0 and np.isfinite(alpha) and np.isfinite(beta)):
        return None
    return np.array([p0, p0 + alpha * v0, p1 - beta * v1, p1])


def _hermite_fit(
    p0: FloatArray, v0: FloatArray, p1: FloatArray, v1: FloatArray, true: FloatArray, u: FloatArray
) -> tuple[FloatArray, float]:
    """The cubic from p0 to p1 along v0 and v1 nearest ``true`` (samples at ``u``), and its error.

    The Hermite interpolant has inner points p0 + v0 and p1 − v1; scaling them to p0 + α·v0
    and p1 − β·v1 keeps the ends and their tangent directions (G1 joins stay exact). The
    offsets from the samples at given cubic parameters are linear in (α, β): a 2 × 2
    least-squares solve. The parameters start equal to the segment's and are then moved, up
    to ``REPARAMETRIZE`` times, to each sample's nearest point on the cubic (one Newton
    step each, as in Schneider's curve fitting), as long as they stay increasing from 0 to
    1: the cubic need not move along the curve at the segment's speed. The error is the
    largest distance between each sample and its cubic point; the best cubic found is
    returned, never worse than the interpolant at equal parameters.
    """
    plain = np.array([p0, p0 + v0, p1 - v1, p1])
    best, err = plain, float(np.max(np.hypot(*(true - _cubic_points(plain, u)).T)))
    uu = u
    for k in range(REPARAMETRIZE + 1):
        cub = _lengths(p0, v0, p1, v1, true, uu)
        if cub is None:
            break
        off = _cubic_points(cub, uu) - true
        e = float(np.max(np.hypot(*off.T)))
        if e < err:
            best, err = cub, e
        if k == REPARAMETRIZE:
            break
        s = 1.0 - uu
        d1 = 3.0 * ((s * s)[:, None] * (cub[1] - cub[0]) + (2.0 * s * uu)[:, None] * (cub[2] - cub[1])
                    + (uu * uu)[:, None] * (cub[3] - cub[2]))  # fmt: skip
        d2 = 6.0 * (s[:, None] * (cub[2] - 2.0 * cub[1] + cub[0]) + uu[:, None] * (cub[3] - 2.0 * cub[2] + cub[1]))
        num = np.sum(off * d1, axis=1)
        den = np.sum(d1 * d1, axis=1) + np.sum(off * d2, axis=1)
        step = np.where(den > 0.0, num / np.where(den > 0.0, den, 1.0), 0.0)
        nxt = np.clip(uu - step, 0.0, 1.0)
        nxt[0], nxt[-1] = 0.0, 1.0
        if not (np.all(np.isfinite(nxt)) and np.all(np.diff(nxt) > 0.0)):
            break
        uu = nxt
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
