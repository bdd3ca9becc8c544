"""Rational κ-curves [YAN21, ch. 6]: automatic weights and their exact chain rule.

With fixed weights (``"unit"``, explicit per-point values) a rational κ-curve is the
generic three-point family of :mod:`solver.generic` with the ``RATIONAL`` basis. With an
automatic weight rule the weight of segment i is a function of its control polygon,
w_i = w(Q_{i,0}, c_i, Q_{i,2}), and is substituted into the conditions, so the unknowns
stay (c, λ, t) and every row gains the terms ∂row/∂w·∂w/∂(c, λ). At the solution the
weights equal their rule exactly, which is the zero of the weight energy E_w (eq. 6.18):
the energy of eq. 6.22 is zero there and Newton on the conditions is its minimiser.

Rules (e₀ = Q₀ − c, e₂ = Q₂ − c):

- ``HALF_ANGLE`` (§6.3.2): |e₂ − e₀| / (|e₀| + |e₂|), which is sin(∠Q₀cQ₂ / 2) on an
  isosceles polygon (the dissertation's |Q₀Q₂| / 2|Q₀Q₁|) and symmetric otherwise;
- ``MIN_ECCENTRICITY`` (§6.3.3, eq. 6.7): √(|e₂ − e₀|² / 2(|e₀|² + |e₂|²));
- ``CLAMPED`` (§6.3.4, eq. 6.8): max(μ·w_ME, ½).

The tension μ scales every rule (the option is the user's for ``CLAMPED`` only; the fit
raises it for any rule when the given one leaves no curve with its maxima at the points,
see :func:`solver.fitting.fit`).

All three give the circle's weight cos(θ/2) on an arc of central angle θ, so co-circular
input is reproduced when every segment is a minor arc the rule can reach (the clamp
limits arcs to 120°).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver import generic, kappa
from solver.bases import ORDER, RATIONAL, series

FIXED = 0
HALF_ANGLE = 1
MIN_ECCENTRICITY = 2
CLAMPED = 3

#: Lower clamp of eq. 6.8.
CLAMP = 0.5
#: Floor of the unclamped rules: w → 0 turns a segment into its chord and the conditions
#: degenerate (§6.3.3); a weight this small is a cusp for any drawing purpose.
FLOOR = 1e-3
#: Below this edge length (squared for a0, a2; unit box) a polygon counts as degenerate and
#: its weight as 1 (far above every square that could underflow in the gradients).
TINY = 1e-100


@njit(cache=True, error_model="numpy")
def weight(
    mode: int, mu: float, e0x: float, e0y: float, e2x: float, e2y: float
) -> tuple[float, float, float, float, float]:  # noqa: E501
    """Weight of a segment and its gradient by (e₀, e₂): ``(w, ∂w/∂e₀ₓ, ∂w/∂e₀ᵧ, ∂w/∂e₂ₓ, ∂w/∂e₂ᵧ)``."""
    dx = e2x - e0x
    dy = e2y - e0y
    nn = dx * dx + dy * dy
    a0 = e0x * e0x + e0y * e0y
    a2 = e2x * e2x + e2y * e2y
    if mode == HALF_ANGLE:
        r0 = math.sqrt(a0)
        r2 = math.sqrt(a2)
        rn = math.sqrt(nn)
        sm = r0 + r2
        if sm <= TINY or rn <= TINY or r0 <= TINY or r2 <= TINY:
            return 1.0, 0.0, 0.0, 0.0, 0.0
        w = mu * rn / sm
        if w <= FLOOR:
            return FLOOR, 0.0, 0.0, 0.0, 0.0
        g0 = -mu / (rn * sm)
        k0 = -mu * rn / (sm * sm * r0) if r0 > 0.0 else 0.0
        k2 = -mu * rn / (sm * sm * r2) if r2 > 0.0 else 0.0
        return w, g0 * dx + k0 * e0x, g0 * dy + k0 * e0y, -g0 * dx + k2 * e2x, -g0 * dy + k2 * e2y
    m = 2.0 * (a0 + a2)
    if a0 <= TINY or a2 <= TINY:
        return 1.0, 0.0, 0.0, 0.0, 0.0
    w = math.sqrt(nn / m)
    scale = mu
    if mode == CLAMPED and scale * w <= CLAMP:
        return CLAMP, 0.0, 0.0, 0.0, 0.0
    if scale * w <= FLOOR:
        return FLOOR, 0.0, 0.0, 0.0, 0.0
    # w² = N/M: ∂w = (∂N·M − N·∂M) / (2w·M²), ∂N/∂e₀ = −2(e₂ − e₀), ∂M/∂e₀ = 4e₀
    f = 1.0 / (2.0 * w * m * m)
    g0x = f * (-2.0 * dx * m - nn * 4.0 * e0x)
    g0y = f * (-2.0 * dy * m - nn * 4.0 * e0y)
    g2x = f * (2.0 * dx * m - nn * 4.0 * e2x)
    g2y = f * (2.0 * dy * m - nn * 4.0 * e2y)
    return scale * w, scale * g0x, scale * g0y, scale * g2x, scale * g2y


@njit(cache=True, inline="always", error_model="numpy")
def weight_chain(mode: int, mu: float, cm: np.ndarray, c0: np.ndarray, cp: np.ndarray, lm: float,
                 l0: float, grad: np.ndarray) -> float:  # fmt: skip
    """W of the segment (Q₀ = (1−λₘ)cₘ + λₘc₀, c₀, Q₂ = (1−λ₀)c₀ + λ₀c_p) and ∂w into ``grad``.

    ``grad`` (8,) is ordered (cₘ, λₘ, c₀, λ₀, c_p) like a point row's Jacobian.
    """
    e0x = (1.0 - lm) * (cm[0] - c0[0])
    e0y = (1.0 - lm) * (cm[1] - c0[1])
    e2x = l0 * (cp[0] - c0[0])
    e2y = l0 * (cp[1] - c0[1])
    w, g0x, g0y, g2x, g2y = weight(mode, mu, e0x, e0y, e2x, e2y)
    grad[0] = (1.0 - lm) * g0x
    grad[1] = (1.0 - lm) * g0y
    grad[2] = -(g0x * (cm[0] - c0[0]) + g0y * (cm[1] - c0[1]))
    grad[3] = -(1.0 - lm) * g0x - l0 * g2x
    grad[4] = -(1.0 - lm) * g0y - l0 * g2y
    grad[5] = g2x * (cp[0] - c0[0]) + g2y * (cp[1] - c0[1])
    grad[6] = l0 * g2x
    grad[7] = l0 * g2y
    return w


@njit(cache=True, inline="always", error_model="numpy")
def weight_of(mode: int, mu: float, cm: np.ndarray, c0: np.ndarray, cp: np.ndarray, lm: float, l0: float) -> float:
    """:func:`weight_chain`'s W alone (the same operations, without the gradient)."""
    return weight(mode, mu, (1.0 - lm) * (cm[0] - c0[0]), (1.0 - lm) * (cm[1] - c0[1]),
                  l0 * (cp[0] - c0[0]), l0 * (cp[1] - c0[1]))[0]  # fmt: skip


@njit(cache=True, error_model="numpy")
def weight_partials(t: float, w: float, e0x: float, e0y: float, e2x: float, e2y: float,
                    out: np.ndarray) -> None:  # fmt: skip
    """∂(Aₓ, A_y, h)/∂w of a rational point row at fixed geometry (see :mod:`solver.generic`).

    b_j = N_j/D with ∂D/∂w = 2t(1−t), so ∂b_j/∂w = −b_j·2t(1−t)/D as Taylor series in t.
    """
    b = np.empty((3, ORDER))
    series(RATIONAL, t, w, b)
    m = 1.0 - t
    # −(b_j·M)/D with M = 2t(1−t): the Leibniz product and the quotient rule
    # (:func:`solver.bases.div`) written out in scalars, as they were computed on arrays
    # until session 20: the same operations in the same order, zero terms included, so the
    # same numbers bit for bit, without six temporaries per call
    d0 = m * m + 2.0 * w * t * m + t * t
    d1 = -2.0 * m + 2.0 * w * (1.0 - 2.0 * t) + 2.0 * t
    d2 = 4.0 - 4.0 * w
    g0 = 2.0 * t * m
    g1 = 2.0 - 4.0 * t
    g2 = -4.0
    db0 = np.empty(4)
    db2 = np.empty(4)
    for row, db in ((0, db0), (2, db2)):
        f0, f1, f2, f3 = b[row, 0], b[row, 1], b[row, 2], b[row, 3]
        p0 = 0.0 + f0 * g0
        p1 = 0.0 + f0 * g1 + f1 * g0
        p2 = 0.0 + f0 * g2 + 2.0 * f1 * g1 + f2 * g0
        p3 = 0.0 + f0 * 0.0 + 3.0 * f1 * g2 + 3.0 * f2 * g1 + f3 * g0
        q0 = p0 / d0
        q1 = (p1 - q0 * d1) / d0
        q2 = (p2 - q0 * d2 - 2.0 * q1 * d1) / d0
        q3 = (p3 - q0 * 0.0 - 3.0 * q1 * d2 - 3.0 * q2 * d1) / d0
        db[0] = -q0
        db[1] = -q1
        db[2] = -q2
        db[3] = -q3
    out[0] = db0[0] * e0x + db2[0] * e2x
    out[1] = db0[0] * e0y + db2[0] * e2y
    r1x = b[0, 1] * e0x + b[2, 1] * e2x
    r1y = b[0, 1] * e0y + b[2, 1] * e2y
    r2x = b[0, 2] * e0x + b[2, 2] * e2x
    r2y = b[0, 2] * e0y + b[2, 2] * e2y
    s1x = db0[1] * e0x + db2[1] * e2x
    s1y = db0[1] * e0y + db2[1] * e2y
    s2x = db0[2] * e0x + db2[2] * e2x
    s2y = db0[2] * e0y + db2[2] * e2y
    w0 = b[0, 1] * b[2, 2] - b[2, 1] * b[0, 2]
    w1 = b[0, 1] * b[2, 3] - b[2, 1] * b[0, 3]
    dw0 = db0[1] * b[2, 2] + b[0, 1] * db2[2] - db2[1] * b[0, 2] - b[2, 1] * db0[2]
    dw1 = db0[1] * b[2, 3] + b[0, 1] * db2[3] - db2[1] * b[0, 3] - b[2, 1] * db0[3]
    rho = w1 / (3.0 * w0)
    drho = (dw1 * w0 - w1 * dw0) / (3.0 * w0 * w0)
    rr = r1x * r1x + r1y * r1y
    out[2] = (s1x * r2x + s1y * r2y + r1x * s2x + r1y * s2y - drho * rr
              - 2.0 * rho * (r1x * s1x + r1y * s1y))  # fmt: skip


@njit(cache=True, error_model="numpy")
def point_rows_auto(mode: int, mu: float, cm: np.ndarray, c0: np.ndarray, cp: np.ndarray, lm: float,
                    l0: float, t: float, p: np.ndarray, res: np.ndarray, jac: np.ndarray,
                    jac_t: np.ndarray) -> tuple[float, float]:  # fmt: skip
    """:func:`solver.generic.point_rows` with the weight substituted by its rule."""
    grad = np.empty(8)
    w = weight_chain(mode, mu, cm, c0, cp, lm, l0, grad)
    vertex, scale = generic.point_rows(RATIONAL, w, cm, c0, cp, lm, l0, t, p, res, jac, jac_t)
    part = np.empty(3)
    e0x = (1.0 - lm) * (cm[0] - c0[0])
    e0y = (1.0 - lm) * (cm[1] - c0[1])
    e2x = l0 * (cp[0] - c0[0])
    e2y = l0 * (cp[1] - c0[1])
    weight_partials(t, w, e0x, e0y, e2x, e2y, part)
    for i in range(3):
        for j in range(8):
            jac[i, j] += part[i] * grad[j]
    return vertex, scale


@njit(cache=True, error_model="numpy")
def point_residual_auto(mode: int, mu: float, cm: np.ndarray, c0: np.ndarray, cp: np.ndarray, lm: float,
                        l0: float, t: float, p: np.ndarray, res: np.ndarray) -> float:  # fmt: skip
    """:func:`point_rows_auto`'s residuals ``res`` and scale alone, bit for bit (the merit's need)."""
    w = weight_of(mode, mu, cm, c0, cp, lm, l0)
    return generic.point_residual(RATIONAL, w, cm, c0, cp, lm, l0, t, p, res)


@njit(cache=True, error_model="numpy")
def join_row_auto(mode: int, mu0: float, mu1: float, cm: np.ndarray, c0: np.ndarray, cp: np.ndarray,
                  cpp: np.ndarray, lm: float, l0: float, lp: float,
                  jac: np.ndarray) -> tuple[float, float]:  # fmt: skip
    """:func:`solver.kappa.join_row` with end factors 1/w² from the weight rule of both segments."""
    g0 = np.empty(8)
    g1 = np.empty(8)
    w0 = weight_chain(mode, mu0, cm, c0, cp, lm, l0, g0)
    w1 = weight_chain(mode, mu1, c0, cp, cpp, l0, lp, g1)
    fe = 1.0 / (w0 * w0)
    fs = 1.0 / (w1 * w1)
    r, scale = kappa.join_row(cm, c0, cp, cpp, lm, l0, lp, fe, fs, jac)
    s0, s1 = kappa.join_areas(cm, c0, cp, cpp)
    if s0 + s1 <= kappa.FLAT_AREA:
        return r, scale
    term0 = (1.0 - lm) * s0 * (1.0 - l0) * (1.0 - l0)
    term1 = lp * s1 * l0 * l0
    dr0 = -2.0 * term0 / (w0 * w0 * w0)
    dr1 = 2.0 * term1 / (w1 * w1 * w1)
    for j in range(8):
        jac[j] += dr0 * g0[j]
        jac[3 + j] += dr1 * g1[j]
    return r, scale


@njit(cache=True, error_model="numpy")
def join_residual_auto(mode: int, mu0: float, mu1: float, cm: np.ndarray, c0: np.ndarray, cp: np.ndarray,
                       cpp: np.ndarray, lm: float, l0: float, lp: float) -> tuple[float, float]:  # fmt: skip
    """:func:`join_row_auto`'s residual and scale alone, bit for bit (the merit's need)."""
    w0 = weight_of(mode, mu0, cm, c0, cp, lm, l0)
    w1 = weight_of(mode, mu1, c0, cp, cpp, l0, lp)
    return kappa.join_residual(cm, c0, cp, cpp, lm, l0, lp, 1.0 / (w0 * w0), 1.0 / (w1 * w1))
