"""Curve -> cubic Béziers only (SVG ``C``, Lottie, Figma vector networks).

Polynomial segments convert exactly: a line to the cubic with inner points at its
thirds, a quadratic by degree elevation (c₁ = p₀ + ⅔(p₁ − p₀), c₂ = p₂ + ⅔(p₁ − p₂)),
a cubic as it is. Rational and trigonometric segments have no exact cubic form: each is
replaced by cubic Hermite interpolants of its own points and derivatives at its ends (so
G1 joins stay exact), split in halves of the parameter until the distance between the
cubic and the segment at equal parameters, sampled, is below the tolerance; that distance
bounds the Hausdorff distance, and its maximum is reported.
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
    seg = np.array([index])
    while stack:
        a, b, depth = stack.pop()
        p0, d0, _, _ = ss.derivatives(seg, np.array([a]))
        p1, d1, _, _ = ss.derivatives(seg, np.array([b]))
        h = (b - a) / 3.0
        cub = np.array([p0[0], p0[0] + h * d0[0], p1[0] - h * d1[0], p1[0]])
        u = np.linspace(0.0, 1.0, SAMPLES)
        true = ss.evaluate(np.full(SAMPLES, index), a + (b - a) * u)
        err = float(np.max(np.hypot(*(true - _cubic_points(cub, u)).T)))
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
