"""Bernstein evaluation, derivatives and curvature of polynomial Bézier segments (any degree).

Sign convention (used everywhere in kcurve): signed curvature
``κ = (c′ × c″) / |c′|³`` with ``a × b = aₓb_y − a_yb_x`` is positive for a
counter-clockwise turn in a right-handed (y up) frame, hence clockwise on a y-down screen.
"""

from __future__ import annotations

from math import comb

import numpy as np

from solver.points import FloatArray


def bernstein(degree: int, t: FloatArray) -> FloatArray:
    """Bernstein basis values ``C(k,j)·tʲ(1−t)ᵏ⁻ʲ``.

    Parameters
    ----------
    degree : int
    t : (...,) float64 array

    Returns
    -------
    b : (..., degree + 1) float64 array
    """
    t = np.asarray(t, dtype=np.float64)[..., None]
    j = np.arange(degree + 1)
    coef = np.array([comb(degree, int(i)) for i in j], dtype=np.float64)
    return coef * t**j * (1.0 - t) ** (degree - j)


def evaluate_at(controls: FloatArray, t: FloatArray) -> FloatArray:
    """Point of each segment at its own parameter: controls (k, d + 1, 2), t (k,) -> (k, 2).

    The hot path of diagnostics: an explicit Bernstein sum over the (few) control points,
    no einsum and no (k, s, d + 1) temporaries.
    """
    t = np.asarray(t, dtype=np.float64)
    d = controls.shape[1] - 1
    if d < 0:
        return np.zeros((len(t), 2))
    s = 1.0 - t
    out = np.zeros((len(t), 2))
    for j in range(d + 1):
        w = comb(d, j) * t**j * s ** (d - j)
        out += w[:, None] * controls[:, j]
    return out


def evaluate(controls: FloatArray, t: FloatArray) -> FloatArray:
    """Points of Bézier segments.

    Parameters
    ----------
    controls : (m, k + 1, 2) float64 array
    t : (m, s) float64 array
        Parameters per segment.

    Returns
    -------
    points : (m, s, 2) float64 array
    """
    b = bernstein(controls.shape[1] - 1, t)
    out: FloatArray = np.einsum("msj,mjd->msd", b, controls)
    return out


def derivative(controls: FloatArray) -> FloatArray:
    """Control points of the hodograph: ``k·(P_{j+1} − P_j)``, shape (m, k, 2)."""
    k = controls.shape[1] - 1
    out: FloatArray = k * np.diff(controls, axis=1)
    return out


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """z-component of the cross product of (..., 2) arrays."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def curvature(controls: FloatArray, t: FloatArray) -> FloatArray:
    """Signed curvature ``(c′ × c″)/|c′|³`` of Bézier segments at parameters ``t``.

    Parameters
    ----------
    controls : (m, k + 1, 2) float64 array, k >= 2
    t : (m, s) float64 array

    Returns
    -------
    kappa : (m, s) float64 array
        ``inf`` with the sign of the turn where the speed vanishes (a cusp), 0 on straight
        stretches.
    """
    d1 = derivative(controls)
    d2 = derivative(d1)
    v = evaluate(d1, t)
    a = evaluate(d2, t)
    num = cross(v, a)
    speed = np.hypot(v[..., 0], v[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        k = num / speed**3
    k = np.where(speed > 0.0, k, np.copysign(np.inf, num))
    return np.where(num == 0.0, 0.0, k)


def tangent(controls: FloatArray, t: FloatArray) -> FloatArray:
    """First derivative c′(t) of Bézier segments, shape (m, s, 2)."""
    return evaluate(derivative(controls), t)
