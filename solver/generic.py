"""Primitives for any three-point basis of :mod:`solver.bases`, in the form of :mod:`solver.kappa`.

The εκ-curves (cubic Bernstein and trigonometric) and the rational κ-curves differ from
κ-curves only in the basis of a segment, so one set of formulas serves them all; κ itself
keeps its hand-reduced primitives in :mod:`solver.kappa` (identical values, fewer flops).

The vertex condition (derived in ``docs/derivations/families.md``)
------------------------------------------------------------------
With e₀ = Q₀ − c, e₂ = Q₂ − c, r⁽ᵏ⁾ = b₀⁽ᵏ⁾e₀ + b₂⁽ᵏ⁾e₂ and W = b₀′b₂″ − b₂′b₀″,
κ = W·det(e₀, e₂)/|r′|³, so

    d ln|κ|/dt = W′/W − 3 r′·r″/|r′|² = −3 h/|r′|²,    h = r′·r″ − ρ|r′|²,  ρ = W′/(3W).

h < 0 where |κ| rises and h > 0 where it falls: the curvature maximum of the segment is
the root of h with h′ > 0. For κ-curves W is constant, ρ = 0, and h = r′·r″ is eq. 4.5.
The published trigonometric implementation keeps r′·r″ and drops the ρ|r′|² term (the
|c′|² factor of ../shared/DESIGN.md §3.7); with it the root is the exact peak of |κ|.

The plain local step for t (the analogue of eq. 5.7) eliminates c through the
interpolation P = b₀Q₀ + b₁c + b₂Q₂: since h is homogeneous of degree 2 in (e₀, e₂),
G(t) = b₁² h = h(ê₀, ê₂) with ê₀ = (1 − b₂)Q₀ + b₂Q₂ − P and ê₂ = b₀Q₀ + (1 − b₀)Q₂ − P,
which is finite on [0, 1], negative at 0 and positive at 1 ([YAN21] Theorem 3 for κ,
[MIU21] App. A.2 for the cubic; checked on random input for the others). A safeguarded
regula falsi finds its root.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from solver.bases import series

#: Relative size of h′ below which a segment counts as having constant |κ| (a circle arc).
FLAT_SLOPE = 1e-9
#: Regula-falsi cap and stop width of :func:`local_parameter`.
ROOT_STEPS = 80
ROOT_WIDTH = 4e-16


@njit(cache=True, inline="always", error_model="numpy")
def _h_terms(
    b: np.ndarray, e0x: float, e0y: float, e2x: float, e2y: float
) -> tuple[float, float, float, float, float, float, float, float]:  # noqa: E501
    """r′, r″ components, ρ and h for the basis series ``b`` and edges e₀, e₂."""
    r1x = b[0, 1] * e0x + b[2, 1] * e2x
    r1y = b[0, 1] * e0y + b[2, 1] * e2y
    r2x = b[0, 2] * e0x + b[2, 2] * e2x
    r2y = b[0, 2] * e0y + b[2, 2] * e2y
    w0 = b[0, 1] * b[2, 2] - b[2, 1] * b[0, 2]
    w1 = b[0, 1] * b[2, 3] - b[2, 1] * b[0, 3]
    rho = w1 / (3.0 * w0) if w0 != 0.0 else 0.0
    h = r1x * r2x + r1y * r2y - rho * (r1x * r1x + r1y * r1y)
    return r1x, r1y, r2x, r2y, w0, w1, rho, h


@njit(cache=True, error_model="numpy")
def vertex_function(kind: int, s: float, q0x: float, q0y: float, px: float, py: float,
                    q2x: float, q2y: float, t: float, b: np.ndarray) -> float:  # fmt: skip
    """G(t) = b₁(t)²·h(t) with c eliminated by the interpolation of P (module notes)."""
    series(kind, t, s, b)
    b0 = b[0, 0]
    b2 = b[2, 0]
    e0x = (1.0 - b2) * q0x + b2 * q2x - px
    e0y = (1.0 - b2) * q0y + b2 * q2y - py
    e2x = b0 * q0x + (1.0 - b0) * q2x - px
    e2y = b0 * q0y + (1.0 - b0) * q2y - py
    return _h_terms(b, e0x, e0y, e2x, e2y)[7]


@njit(cache=True, error_model="numpy")
def local_parameter(kind: int, s: float, q0x: float, q0y: float, px: float, py: float,
                    q2x: float, q2y: float, guess: float) -> float:  # fmt: skip
    """t_i: the root in [0, 1] of G (module notes) for ends Q₀, Q₂ and point P.

    Illinois regula falsi in a bracket that starts at [0, 1] and is narrowed by ``guess``.
    If G has no sign change (a degenerate segment) the end where it is closer to zero wins.
    """
    b = np.empty((3, 5))
    lo = 0.0
    hi = 1.0
    flo = vertex_function(kind, s, q0x, q0y, px, py, q2x, q2y, lo, b)
    fhi = vertex_function(kind, s, q0x, q0y, px, py, q2x, q2y, hi, b)
    if flo >= 0.0 or fhi <= 0.0:
        if flo >= 0.0 and fhi <= 0.0:
            return 0.5
        return 0.0 if flo >= 0.0 else 1.0
    if 0.0 < guess < 1.0:
        for probe in (guess - 1e-3, guess + 1e-3):
            if lo < probe < hi:
                fp = vertex_function(kind, s, q0x, q0y, px, py, q2x, q2y, probe, b)
                if fp < 0.0:
                    lo, flo = probe, fp
                elif fp > 0.0:
                    hi, fhi = probe, fp
                else:
                    return probe
    side = 0
    x = 0.5 * (lo + hi)
    for _ in range(ROOT_STEPS):
        x = hi - fhi * (hi - lo) / (fhi - flo)
        if not lo < x < hi:
            x = 0.5 * (lo + hi)
        fx = vertex_function(kind, s, q0x, q0y, px, py, q2x, q2y, x, b)
        if fx == 0.0:
            return x
        if fx < 0.0:
            lo, flo = x, fx
            if side < 0:
                fhi *= 0.5
            side = -1
        else:
            hi, fhi = x, fx
            if side > 0:
                flo *= 0.5
            side = 1
        if hi - lo <= ROOT_WIDTH:
            break
    return x


@njit(cache=True, inline="always", error_model="numpy")
def _point_terms(
    kind: int, s: float, cm: np.ndarray, c0: np.ndarray, cp: np.ndarray, lm: float, l0: float, t: float,
    p: np.ndarray, res: np.ndarray, b: np.ndarray,
) -> tuple[float, float, float, float, float, float, float, float, float, float, float, float]:  # fmt: skip
    """Point k's residuals into ``res`` (its series into ``b``); the edges e₀, e₂ and h terms."""
    series(kind, t, s, b)
    q0x = (1.0 - lm) * cm[0] + lm * c0[0]
    q0y = (1.0 - lm) * cm[1] + lm * c0[1]
    q2x = (1.0 - l0) * c0[0] + l0 * cp[0]
    q2y = (1.0 - l0) * c0[1] + l0 * cp[1]
    e0x = q0x - c0[0]
    e0y = q0y - c0[1]
    e2x = q2x - c0[0]
    e2y = q2y - c0[1]
    res[0] = c0[0] + b[0, 0] * e0x + b[2, 0] * e2x - p[0]
    res[1] = c0[1] + b[0, 0] * e0y + b[2, 0] * e2y - p[1]
    r1x, r1y, r2x, r2y, w0, w1, rho, h = _h_terms(b, e0x, e0y, e2x, e2y)
    res[2] = h
    return e0x, e0y, e2x, e2y, r1x, r1y, r2x, r2y, w0, w1, rho, h


@njit(cache=True, error_model="numpy")
def point_residual(kind: int, s: float, cm: np.ndarray, c0: np.ndarray, cp: np.ndarray, lm: float,
                   l0: float, t: float, p: np.ndarray, res: np.ndarray) -> float:  # fmt: skip
    """:func:`point_rows`' residuals ``res`` and scale alone, bit for bit (the merit's need)."""
    _, _, _, _, r1x, r1y, r2x, r2y, _, _, rho, _ = _point_terms(kind, s, cm, c0, cp, lm, l0, t, p, res,
                                                                 np.empty((3, 5)))  # fmt: skip
    rr = r1x * r1x + r1y * r1y
    return math.sqrt(rr) * (math.sqrt(r2x * r2x + r2y * r2y) + abs(rho) * math.sqrt(rr))


@njit(cache=True, error_model="numpy")
def point_rows(kind: int, s: float, cm: np.ndarray, c0: np.ndarray, cp: np.ndarray, lm: float,
               l0: float, t: float, p: np.ndarray, res: np.ndarray, jac: np.ndarray,
               jac_t: np.ndarray) -> tuple[float, float]:  # fmt: skip
    """Residuals and Jacobian of point k's rows, as :func:`solver.kappa.point_rows`.

    ``res = (Aₓ, A_y, h)`` with A = r(t) − P and h the vertex function of the module notes;
    ``jac`` (3, 9) by (c_{k−1}, λ_{k−1}, c_k, λ_k, c_{k+1}, ·) and ``jac_t`` (3,) by t.
    Returns the Newton estimate t − h/h′ of the vertex (t itself when h′ <= 0) and the
    row's scale |r′|·(|r″| + |ρ|·|r′|).
    """
    b = np.empty((3, 5))
    e0x, e0y, e2x, e2y, r1x, r1y, r2x, r2y, w0, w1, rho, h = _point_terms(kind, s, cm, c0, cp, lm, l0, t, p,
                                                                           res, b)  # fmt: skip
    r3x = b[0, 3] * e0x + b[2, 3] * e2x
    r3y = b[0, 3] * e0y + b[2, 3] * e2y
    w2 = b[0, 2] * b[2, 3] + b[0, 1] * b[2, 4] - b[2, 2] * b[0, 3] - b[2, 1] * b[0, 4]
    drho = (w2 * w0 - w1 * w1) / (3.0 * w0 * w0) if w0 != 0.0 else 0.0
    rr = r1x * r1x + r1y * r1y
    ra = r1x * r2x + r1y * r2y
    jac[:, :] = 0.0
    # interpolation rows
    ex = c0[0] - cm[0]
    ey = c0[1] - cm[1]
    fx = cp[0] - c0[0]
    fy = cp[1] - c0[1]
    wm = b[0, 0] * (1.0 - lm)
    w_0 = b[0, 0] * lm + b[1, 0] + b[2, 0] * (1.0 - l0)
    wp = b[2, 0] * l0
    jac[0, 0] = wm
    jac[1, 1] = wm
    jac[0, 2] = b[0, 0] * ex
    jac[1, 2] = b[0, 0] * ey
    jac[0, 3] = w_0
    jac[1, 4] = w_0
    jac[0, 5] = b[2, 0] * fx
    jac[1, 5] = b[2, 0] * fy
    jac[0, 6] = wp
    jac[1, 7] = wp
    jac_t[0] = r1x
    jac_t[1] = r1y
    # vertex row: ∂h/∂e₀ = b₀″r′ + b₀′r″ − 2ρ b₀′r′ (likewise e₂); Q₀ = (1−λ)c_{k−1} + λc_k
    g0x = b[0, 2] * r1x + b[0, 1] * r2x - 2.0 * rho * b[0, 1] * r1x
    g0y = b[0, 2] * r1y + b[0, 1] * r2y - 2.0 * rho * b[0, 1] * r1y
    g2x = b[2, 2] * r1x + b[2, 1] * r2x - 2.0 * rho * b[2, 1] * r1x
    g2y = b[2, 2] * r1y + b[2, 1] * r2y - 2.0 * rho * b[2, 1] * r1y
    jac[2, 0] = (1.0 - lm) * g0x
    jac[2, 1] = (1.0 - lm) * g0y
    jac[2, 2] = g0x * ex + g0y * ey
    jac[2, 3] = (lm - 1.0) * g0x - l0 * g2x
    jac[2, 4] = (lm - 1.0) * g0y - l0 * g2y
    jac[2, 5] = g2x * fx + g2y * fy
    jac[2, 6] = l0 * g2x
    jac[2, 7] = l0 * g2y
    jac_t[2] = r2x * r2x + r2y * r2y + r1x * r3x + r1y * r3y - drho * rr - 2.0 * rho * ra
    scale = math.sqrt(rr) * (math.sqrt(r2x * r2x + r2y * r2y) + abs(rho) * math.sqrt(rr))
    # |h′| at rounding level of its terms: |κ| is constant along the segment (a circular
    # arc), every t is a (weak) maximum, and t is left where it is (no bound is implied)
    size = r2x * r2x + r2y * r2y + abs(r1x * r3x + r1y * r3y) + abs(drho) * rr + abs(2.0 * rho * ra)
    if abs(jac_t[2]) <= FLAT_SLOPE * size:
        jac_t[2] = 0.0
        return t, scale
    if jac_t[2] > 0.0:
        return t - h / jac_t[2], scale
    # h′ <= 0: t is no curvature maximum (a minimum of |κ| when h′ < 0, possible for the
    # trigonometric basis and for rational weights below 1 at sharp turns); the maxima of
    # the segment are then at its ends, and the sign of h says towards which end |κ| rises
    if h > 0.0:
        return -1.0, scale
    if h < 0.0:
        return 2.0, scale
    return t, scale
