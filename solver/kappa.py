"""Family: polynomial quadratic κ-curves [YAN21, ch. 5], [YAN17].

Stage banner, as in the dissertation: each interior point P_i owns one quadratic Bézier
segment (Q_{i,0}, c_i, Q_{i,2}) that passes through P_i at its curvature vertex t_i
(eq. 5.2/5.3); consecutive segments meet at the join q_i = (1−λ_i)·c_i + λ_i·c_{i+1}
(G1, eq. 5.4) with equal curvature magnitude (eq. 5.5).

This module supplies only the primitive, in the form :mod:`solver.local_global` consumes:

- :func:`basis` — the interpolation row weights of eq. 5.14;
- :func:`local_parameter` — the plain local step for t_i (eq. 5.7, [YAN21, Theorem 3]);
- :func:`join_ratio` — the plain local step for λ_i (eq. 5.13);
- :func:`point_rows` — residual and Jacobian of eq. 5.2 and of the vertex condition;
- :func:`join_row` — residual and Jacobian of the |κ| condition eq. 5.12.

Notation of the padded arrays: for point k the neighbouring middles are
``cm, c0, cp`` (c_{k−1}, c_k, c_{k+1}) and the join ratios ``lm, l0`` (λ_{k−1}, λ_k).

References
----------
[YAN17] Z. Yan, S. Schiller, G. Wilensky, N. Carr, S. Schaefer, "κ-Curves: Interpolation at
Local Maximum Curvature", ACM Trans. Graph. 36(4), 2017. doi:10.1145/3072959.3073692
[YAN21] Z. Yan, "Control of Curvature Extrema in Curve Modeling", PhD dissertation,
Texas A&M University, 2021, ch. 5.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.points import FloatArray
from solver.roots import cubic_root_unit

#: Below this value (unit-box area) both triangle areas of a join count as zero: the join
#: lies on a straight stretch, and λ_i = ½ (the limit of eq. 5.13 with its ε guard).
FLAT_AREA = 1e-28


@njit(cache=True, inline="always", error_model="numpy")
def basis(t: float) -> tuple[float, float, float]:
    """Weights of (Q_{i,0}, c_i, Q_{i,2}) in c_i(t): ``((1−t)², 2t(1−t), t²)`` (eq. 5.1)."""
    s = 1.0 - t
    return s * s, 2.0 * t * s, t * t


@njit(cache=True, inline="always", error_model="numpy")
def local_parameter(
    q0x: float, q0y: float, px: float, py: float, q1x: float, q1y: float, guess: float
) -> float:
    """Return t_i: the unique root in [0, 1] of eq. 5.7 for ends Q_{i,0}, Q_{i,2} and point P_i.

    ``guess`` (the previous t_i, say) starts the root finder; outside (0, 1) the chord
    ratio |v₀|/(|v₀| + |v₂|) is used instead.

    Notes
    -----
    In Bernstein form the cubic of eq. 5.7 has coefficients
    ``(−|v₀|², −v₀·v₂/3, v₀·v₂/3, |v₂|²)`` with v₀ = Q_{i,0} − P_i, v₂ = Q_{i,2} − P_i,
    which has exactly one root in [0, 1] [YAN21, Theorem 3, eq. 5.8].
    """
    v0x = q0x - px
    v0y = q0y - py
    v2x = q1x - px
    v2y = q1y - py
    n0 = v0x * v0x + v0y * v0y
    n2 = v2x * v2x + v2y * v2y
    w = (v0x * v2x + v0y * v2y) / 3.0
    if not 0.0 < guess < 1.0:
        r0 = math.sqrt(n0)
        r2 = math.sqrt(n2)
        guess = r0 / (r0 + r2) if r0 + r2 > 0.0 else 0.5
    return cubic_root_unit(-n0, -w, w, n2, guess)


@njit(cache=True, inline="always", error_model="numpy")
def triangle(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """Twice the signed area of (a, b, c): ``(b − a) × (c − b)``."""
    return (bx - ax) * (cy - by) - (by - ay) * (cx - bx)


@njit(cache=True, inline="always", error_model="numpy")
def join_ratio(s0: float, s1: float, lm: float, lp: float, fe: float, fs: float) -> float:
    """λ_i of eq. 5.13 from the triangle areas s0 = |Δ(c_{i−1}, c_i, c_{i+1})|, s1 = |Δ(c_i, …)|.

    ``fe`` and ``fs`` are the end factors of the two segments (|κ| per unit of
    det/edge³ at the end of segment i and the start of segment i+1; 1 for κ-curves, see
    :func:`solver.bases.end_factor`): eq. 10 of [MIU21] and eq. 6.14 of [YAN21] are this
    formula with factors (1−a)/a² and 1/w².
    """
    a = math.sqrt(fe * s0 * (1.0 - lm))
    b = math.sqrt(fs * s1 * lp)
    if a + b <= math.sqrt(FLAT_AREA):
        return 0.5
    return a / (a + b)


@njit(cache=True, inline="always", error_model="numpy")
def point_rows(
    cm: FloatArray,
    c0: FloatArray,
    cp: FloatArray,
    lm: float,
    l0: float,
    t: float,
    p: FloatArray,
    res: FloatArray,
    jac: FloatArray,
    jac_t: FloatArray,
) -> tuple[float, float]:
    """Residuals and Jacobian of point k's interpolation (eq. 5.2) and vertex condition.

    Parameters
    ----------
    cm, c0, cp : (2,) float64 arrays
        c_{k−1}, c_k, c_{k+1}.
    lm, l0 : float
        λ_{k−1}, λ_k.
    t : float
        t_k.
    p : (2,) float64 array
        P_k.
    res : (3,) float64 array
        Out: ``(Aₓ, A_y, B)`` with A = c_k(t) − P_k and B = (u + t·d)·d, where
        u = c_k − Q_{k,0} and d = Q_{k,0} − 2c_k + Q_{k,2}; B = 0 is eq. 5.3 without its
        division, and B ≷ 0 says whether |κ| falls or rises through t.
    jac : (3, 9) float64 array
        Out: derivatives by (c_{k−1}, λ_{k−1}, c_k, λ_k, c_{k+1}, ·) in blocks of
        (x, y, λ); the last λ column is zero.
    jac_t : (3,) float64 array
        Out: derivatives by t_k.

    Returns
    -------
    vertex : float
        The vertex parameter t̃ = t − B/|d|² of eq. 4.5 (t itself when |d| = 0).
    scale : float
        |u + t·d|·|d|, the natural size of B: B/scale is the cosine of the angle between
        c_k′(t) and c_k″, bounded however straight the segment is.
    """
    q0x = (1.0 - lm) * cm[0] + lm * c0[0]
    q0y = (1.0 - lm) * cm[1] + lm * c0[1]
    q1x = (1.0 - l0) * c0[0] + l0 * cp[0]
    q1y = (1.0 - l0) * c0[1] + l0 * cp[1]
    a, b, e = basis(t)
    scale = point_residual(cm, c0, cp, lm, l0, t, p, res)
    ux = c0[0] - q0x
    uy = c0[1] - q0y
    dx = q0x - 2.0 * c0[0] + q1x
    dy = q0y - 2.0 * c0[1] + q1y
    dd = dx * dx + dy * dy
    jac[:, :] = 0.0
    # interpolation rows (eq. 5.14 differentiated)
    e0x = c0[0] - cm[0]
    e0y = c0[1] - cm[1]
    e1x = cp[0] - c0[0]
    e1y = cp[1] - c0[1]
    wm = a * (1.0 - lm)
    w0 = a * lm + b + e * (1.0 - l0)
    wp = e * l0
    jac[0, 0] = wm
    jac[1, 1] = wm
    jac[0, 2] = a * e0x
    jac[1, 2] = a * e0y
    jac[0, 3] = w0
    jac[1, 4] = w0
    jac[0, 5] = e * e1x
    jac[1, 5] = e * e1y
    jac[0, 6] = wp
    jac[1, 7] = wp
    jac_t[0] = -2.0 * (1.0 - t) * q0x + (2.0 - 4.0 * t) * c0[0] + 2.0 * t * q1x
    jac_t[1] = -2.0 * (1.0 - t) * q0y + (2.0 - 4.0 * t) * c0[1] + 2.0 * t * q1y
    # vertex row: dB = d·du + g·dd with g = u + 2t·d
    gx = ux + 2.0 * t * dx
    gy = uy + 2.0 * t * dy
    jac[2, 0] = (1.0 - lm) * (gx - dx)
    jac[2, 1] = (1.0 - lm) * (gy - dy)
    jac[2, 2] = (gx - dx) * e0x + (gy - dy) * e0y
    jac[2, 3] = (1.0 - lm) * dx + (lm - 1.0 - l0) * gx
    jac[2, 4] = (1.0 - lm) * dy + (lm - 1.0 - l0) * gy
    jac[2, 5] = gx * e1x + gy * e1y
    jac[2, 6] = l0 * gx
    jac[2, 7] = l0 * gy
    jac_t[2] = dd
    if dd <= 0.0:
        return t, scale
    return t - res[2] / dd, scale


@njit(cache=True, inline="always", error_model="numpy")
def point_residual(
    cm: FloatArray,
    c0: FloatArray,
    cp: FloatArray,
    lm: float,
    l0: float,
    t: float,
    p: FloatArray,
    res: FloatArray,
) -> float:
    """:func:`point_rows` without the Jacobian (for the merit): ``res`` and the scale.

    The same expressions in the same order, so the same numbers to the last bit.
    """
    q0x = (1.0 - lm) * cm[0] + lm * c0[0]
    q0y = (1.0 - lm) * cm[1] + lm * c0[1]
    q1x = (1.0 - l0) * c0[0] + l0 * cp[0]
    q1y = (1.0 - l0) * c0[1] + l0 * cp[1]
    a, b, e = basis(t)
    res[0] = a * q0x + b * c0[0] + e * q1x - p[0]
    res[1] = a * q0y + b * c0[1] + e * q1y - p[1]
    ux = c0[0] - q0x
    uy = c0[1] - q0y
    dx = q0x - 2.0 * c0[0] + q1x
    dy = q0y - 2.0 * c0[1] + q1y
    dd = dx * dx + dy * dy
    res[2] = (ux + t * dx) * dx + (uy + t * dy) * dy
    vx = ux + t * dx
    vy = uy + t * dy
    return math.sqrt((vx * vx + vy * vy) * dd)


@njit(cache=True, inline="always", error_model="numpy")
def join_residual(
    cm: FloatArray,
    c0: FloatArray,
    cp: FloatArray,
    cpp: FloatArray,
    lm: float,
    l0: float,
    lp: float,
    fe: float,
    fs: float,
) -> tuple[float, float]:
    """:func:`join_row` without the Jacobian (for the merit): the residual and its scale, bit for bit."""
    s0 = abs(triangle(cm[0], cm[1], c0[0], c0[1], cp[0], cp[1]))
    s1 = abs(triangle(c0[0], c0[1], cp[0], cp[1], cpp[0], cpp[1]))
    return join_terms(s0, s1, lm, l0, lp, fe, fs)


@njit(cache=True, inline="always", error_model="numpy")
def join_terms(
    s0: float, s1: float, lm: float, l0: float, lp: float, fe: float, fs: float
) -> tuple[float, float]:
    """Join row k's residual and scale from its two triangle areas (see :func:`join_row`)."""
    if s0 + s1 <= FLAT_AREA:
        return l0 - 0.5, 1.0
    g0 = 1.0 - lm
    h0 = 1.0 - l0
    term0 = fe * g0 * s0 * h0 * h0
    term1 = fs * lp * s1 * l0 * l0
    return term0 - term1, term0 + term1


@njit(cache=True, inline="always", error_model="numpy")
def join_row(
    cm: FloatArray,
    c0: FloatArray,
    cp: FloatArray,
    cpp: FloatArray,
    lm: float,
    l0: float,
    lp: float,
    fe: float,
    fs: float,
    jac: FloatArray,
) -> tuple[float, float]:
    """Residual and Jacobian of the |κ| condition at join k (eq. 5.12, cleared of fractions).

    ``C = (1−λ_{k−1})·s_k·(1−λ_k)² − λ_{k+1}·s_{k+1}·λ_k²`` with s_k = |Δ(c_{k−1}, c_k,
    c_{k+1})|: eq. 5.10 = ±eq. 5.11 times the common positive factor λ_k²(1−λ_k)²|c_{k+1}−c_k|³.

    Parameters
    ----------
    cm, c0, cp, cpp : (2,) float64 arrays
        c_{k−1} … c_{k+2}.
    lm, l0, lp : float
        λ_{k−1}, λ_k, λ_{k+1}.
    jac : (12,) float64 array
        Out: derivatives by (c_{k−1}, λ_{k−1}, c_k, λ_k, c_{k+1}, λ_{k+1}, c_{k+2}, ·).

    Returns
    -------
    residual, scale : float
        C, and the sum of its two terms' magnitudes (to make the row dimensionless).
        On a straight stretch (both areas below ``FLAT_AREA``) the row is λ_k − ½.
    """
    d0 = triangle(cm[0], cm[1], c0[0], c0[1], cp[0], cp[1])
    d1 = triangle(c0[0], c0[1], cp[0], cp[1], cpp[0], cpp[1])
    s0 = abs(d0)
    s1 = abs(d1)
    jac[:] = 0.0
    residual, scale = join_terms(s0, s1, lm, l0, lp, fe, fs)
    if s0 + s1 <= FLAT_AREA:
        jac[5] = 1.0
        return residual, scale
    g0 = 1.0 - lm
    h0 = 1.0 - l0
    jac[2] = -fe * s0 * h0 * h0
    jac[5] = -2.0 * fe * g0 * s0 * h0 - 2.0 * fs * lp * s1 * l0
    jac[8] = -fs * s1 * l0 * l0
    al = fe * g0 * h0 * h0 * np.sign(d0)
    be = fs * lp * l0 * l0 * np.sign(d1)
    # ∂Δ(a,b,c)/∂a = (−(c−b)_y, (c−b)_x), ∂/∂c = (−(b−a)_y, (b−a)_x), ∂/∂b = −∂/∂a − ∂/∂c
    ax0 = -(cp[1] - c0[1])
    ay0 = cp[0] - c0[0]
    cx0 = -(c0[1] - cm[1])
    cy0 = c0[0] - cm[0]
    ax1 = -(cpp[1] - cp[1])
    ay1 = cpp[0] - cp[0]
    cx1 = -(cp[1] - c0[1])
    cy1 = cp[0] - c0[0]
    jac[0] = al * ax0
    jac[1] = al * ay0
    jac[3] = al * (-ax0 - cx0) - be * ax1
    jac[4] = al * (-ay0 - cy0) - be * ay1
    jac[6] = al * cx0 - be * (-ax1 - cx1)
    jac[7] = al * cy0 - be * (-ay1 - cy1)
    jac[9] = -be * cx1
    jac[10] = -be * cy1
    return residual, scale


@njit(cache=True, inline="always", error_model="numpy")
def join_areas(cm: FloatArray, c0: FloatArray, cp: FloatArray, cpp: FloatArray) -> tuple[float, float]:
    """Triangle areas |Δ(c_{k−1}, c_k, c_{k+1})| and |Δ(c_k, c_{k+1}, c_{k+2})| of eq. 5.13."""
    d0 = triangle(cm[0], cm[1], c0[0], c0[1], cp[0], cp[1])
    d1 = triangle(c0[0], c0[1], cp[0], cp[1], cpp[0], cpp[1])
    return abs(d0), abs(d1)
