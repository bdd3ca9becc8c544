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

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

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


@njit(cache=True, error_model="numpy")
def _offsets(c: FloatArray, true: FloatArray, u: FloatArray, off: FloatArray) -> float:
    """``off`` = cubic ``c`` at ``u`` − ``true``; returns the largest |off|."""
    worst = 0.0
    for i in range(u.shape[0]):
        t = u[i]
        s = 1.0 - t
        b0, b1, b2, b3 = s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t
        for d in range(2):
            off[i, d] = b0 * c[0, d] + b1 * c[1, d] + b2 * c[2, d] + b3 * c[3, d] - true[i, d]
        worst = max(worst, math.hypot(off[i, 0], off[i, 1]))
    return worst


@njit(cache=True, error_model="numpy")
def _lengths(p0: FloatArray, v0: FloatArray, p1: FloatArray, v1: FloatArray, true: FloatArray,
             u: FloatArray, out: FloatArray) -> bool:  # fmt: skip
    """``out`` = the cubic p0, p0 + α·v0, p1 − β·v1, p1 nearest ``true`` at parameters ``u``.

    False (``out`` untouched) when the 2 × 2 system is singular or α or β is not positive.
    """
    aa = ab = bb = ra = rb = 0.0
    for i in range(u.shape[0]):
        t = u[i]
        s = 1.0 - t
        ca, cb = 3.0 * s * s * t, -3.0 * s * t * t
        wa, wb = s * s * s + 3.0 * s * s * t, 3.0 * s * t * t + t * t * t
        for d in range(2):
            rest = true[i, d] - (wa * p0[d] + wb * p1[d])
            ga, gb = ca * v0[d], cb * v1[d]
            aa += ga * ga
            ab += ga * gb
            bb += gb * gb
            ra += ga * rest
            rb += gb * rest
    det = aa * bb - ab * ab
    if not det > 1e-12 * max(aa * bb, 1e-300):
        return False
    alpha, beta = (ra * bb - rb * ab) / det, (rb * aa - ra * ab) / det
    if not (alpha > 0.0 and beta > 0.0 and math.isfinite(alpha) and math.isfinite(beta)):
        return False
    for d in range(2):
        out[0, d] = p0[d]
        out[1, d] = p0[d] + alpha * v0[d]
        out[2, d] = p1[d] - beta * v1[d]
        out[3, d] = p1[d]
    return True


@njit(cache=True, error_model="numpy")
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
    returned, never worse than the interpolant at equal parameters. Compiled: ~300 µs per
    piece in numpy, most of a trig curve's SVG.
    """
    k = u.shape[0]
    best = np.empty((4, 2))
    for d in range(2):
        best[0, d] = p0[d]
        best[1, d] = p0[d] + v0[d]
        best[2, d] = p1[d] - v1[d]
        best[3, d] = p1[d]
    off = np.empty((k, 2))
    err = _offsets(best, true, u, off)
    uu = u.copy()
    cub = np.empty((4, 2))
    for rnd in range(REPARAMETRIZE + 1):
        if not _lengths(p0, v0, p1, v1, true, uu, cub):
            break
        e = _offsets(cub, true, uu, off)
        if e < err:
            best[:, :] = cub
            err = e
        if rnd == REPARAMETRIZE:
            break
        nxt = np.empty(k)
        ok = True
        for i in range(k):
            t = uu[i]
            s = 1.0 - t
            num = den = 0.0
            for d in range(2):
                d1 = 3.0 * (s * s * (cub[1, d] - cub[0, d]) + 2.0 * s * t * (cub[2, d] - cub[1, d])
                            + t * t * (cub[3, d] - cub[2, d]))  # fmt: skip
                d2 = 6.0 * (s * (cub[2, d] - 2.0 * cub[1, d] + cub[0, d]) + t * (cub[3, d] - 2.0 * cub[2, d] + cub[1, d]))
                num += off[i, d] * d1
                den += d1 * d1 + off[i, d] * d2
            v = t - num / den if den > 0.0 else t
            nxt[i] = min(max(v, 0.0), 1.0)
            if not math.isfinite(nxt[i]):
                ok = False
        nxt[0], nxt[k - 1] = 0.0, 1.0
        for i in range(1, k):
            if not nxt[i] > nxt[i - 1]:
                ok = False
        if not ok:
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
