"""Three-point segment bases of the κ family, as Taylor series in t (compiled with numba).

Every family except Hermite builds segment i from three control points (Q_{i,0}, c_i,
Q_{i,2}) and one shape parameter s_i::

    r(t) = b₀(t; s)·Q₀ + b₁(t; s)·c + b₂(t; s)·Q₂,     b₀ + b₁ + b₂ = 1,

and only the basis differs:

================  ==========================================================  ============
kind              b₀, b₁, b₂                                                  s
================  ==========================================================  ============
``QUADRATIC``     (1−t)², 2t(1−t), t²  (κ-curves, [YAN21] eq. 5.1)             unused
``EPSILON``       (1−t)³ + 3(1−t)²t(1−a), 3a·t(1−t), t³ + 3(1−t)t²(1−a)        a ∈ [2/3, 1)
                  (constrained cubic, [MIU21] eq. 2)
``TRIG``          u² + 2(1−a)u(v + w), 2a·v(u + w) + 4a·uw, w² + 2(1−a)w(u + v) a ∈ [1/2, 1)
                  with u = 1 − S, v = S + C − 1, w = 1 − C, S = sin(πt/2),
                  C = cos(πt/2)  ([MIU21] eq. 17)
``RATIONAL``      (1−t)²/D, 2wt(1−t)/D, t²/D, D = (1−t)² + 2wt(1−t) + t²      w > 0
                  (standard-form rational quadratic, [YAN21] eq. 4.6)
================  ==========================================================  ============

:func:`series` returns b_j and its first four t-derivatives. Everything the solver and the
diagnostics need follows from them generically (:mod:`solver.generic`): with e₀ = Q₀ − c
and e₂ = Q₂ − c, r⁽ᵏ⁾ = b₀⁽ᵏ⁾e₀ + b₂⁽ᵏ⁾e₂ (k ≥ 1), and the curvature factors as
κ = W(t)·det(e₀, e₂)/|r′|³ with W = b₀′b₂″ − b₂′b₀″, a function of the basis alone.

References
----------
[YAN21] Z. Yan, "Control of Curvature Extrema in Curve Modeling", PhD dissertation, 2021.
[MIU21] K. T. Miura et al., "εκ-curves: controlled local curvature extrema", 2021.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

QUADRATIC = 0
EPSILON = 1
TRIG = 2
RATIONAL = 3

#: Number of Taylor terms kept (value and four derivatives).
ORDER = 5
#: Binomial coefficients C(k, j) for k < ORDER (quotient rule, :func:`div`).
_BINOM = np.array([[1.0, 0, 0, 0, 0], [1, 1, 0, 0, 0], [1, 2, 1, 0, 0], [1, 3, 3, 1, 0], [1, 4, 6, 4, 1]])


@njit(cache=True, inline="always", error_model="numpy")
def div(f: np.ndarray, g: np.ndarray, out: np.ndarray) -> None:
    """Derivatives of f/g (g(t) ≠ 0): from f = q·g, q⁽ᵏ⁾ = (f⁽ᵏ⁾ − Σ_{j<k} C(k,j) q⁽ʲ⁾g⁽ᵏ⁻ʲ⁾)/g."""
    for k in range(ORDER):
        s = f[k]
        for j in range(k):
            s -= _BINOM[k, j] * out[j] * g[k - j]
        out[k] = s / g[0]


@njit(cache=True, error_model="numpy")
def series(kind: int, t: float, s: float, out: np.ndarray) -> None:
    """Write b_j⁽ᵏ⁾(t) into ``out[j, k]`` for j = 0, 1, 2 and k = 0 … 4.

    Parameters
    ----------
    kind : int
        ``QUADRATIC``, ``EPSILON``, ``TRIG`` or ``RATIONAL``.
    t : float
        Parameter in [0, 1].
    s : float
        Shape parameter (a, or the weight w); ignored by ``QUADRATIC``.
    out : (3, 5) float64 array
    """
    out[:, :] = 0.0
    if kind == QUADRATIC:
        m = 1.0 - t
        out[0, 0] = m * m
        out[0, 1] = -2.0 * m
        out[0, 2] = 2.0
        out[2, 0] = t * t
        out[2, 1] = 2.0 * t
        out[2, 2] = 2.0
    elif kind == EPSILON:
        # b0 = (1−t)³ + 3(1−a)(1−t)²t, b2 = b0(1 − t) mirrored
        m = 1.0 - t
        q = 1.0 - s
        out[0, 0] = m * m * m + 3.0 * q * m * m * t
        out[0, 1] = -3.0 * m * m + 3.0 * q * (m * m - 2.0 * m * t)
        out[0, 2] = 6.0 * m + 3.0 * q * (-4.0 * m + 2.0 * t)
        out[0, 3] = -6.0 + 18.0 * q
        out[2, 0] = t * t * t + 3.0 * q * t * t * m
        out[2, 1] = 3.0 * t * t + 3.0 * q * (2.0 * t * m - t * t)
        out[2, 2] = 6.0 * t + 3.0 * q * (2.0 * m - 4.0 * t)
        out[2, 3] = 6.0 - 18.0 * q
    elif kind == TRIG:
        # v + w = S and u + v = C, so b0 = u² + 2(1−a)u·S = (1 − S)(1 − (2a−1)S) and
        # b2 = (1 − C)(1 − (2a−1)C): the derivatives follow from those of S, C and of
        # S² = (1 − cos πt)/2, C² = (1 + cos πt)/2; scalars only (with the temporaries of
        # the Leibniz products the series cost ~20× the quadratic's per call, now ~2.5×)
        h = 0.5 * math.pi
        th = h * t
        sn = math.sin(th)
        cs = math.sin(h * (1.0 - t))  # cos(πt/2), mirrored: C(t) = S(1 − t) exactly
        s2 = 2.0 * sn * cs  # sin(πt)
        c2 = cs * cs - sn * sn  # cos(πt)
        p = -2.0 * s
        r = 2.0 * s - 1.0
        h2 = h * h
        h3 = h2 * h
        h4 = h3 * h
        # 1 − S and 1 − C without cancellation where they vanish (as 2 sin² of half angles),
        # and exact where they are 1 (t = 0 and 1: b0(0) = b2(1) = 1, b0(1) = b2(0) = 0)
        if t <= 0.5:
            one_s = 1.0 - sn
            half = math.sin(0.5 * th)
            one_c = 2.0 * half * half
        else:
            half = math.sin(0.5 * h * (1.0 - t))
            one_s = 2.0 * half * half
            one_c = 1.0 - cs
        out[0, 0] = one_s * (1.0 - r * sn)
        out[0, 1] = h * (p * cs + r * s2)
        out[0, 2] = h2 * (2.0 * r * c2 - p * sn)
        out[0, 3] = -h3 * (p * cs + 4.0 * r * s2)
        out[0, 4] = h4 * (p * sn - 8.0 * r * c2)
        out[2, 0] = one_c * (1.0 - r * cs)
        out[2, 1] = -h * (p * sn + r * s2)
        out[2, 2] = -h2 * (p * cs + 2.0 * r * c2)
        out[2, 3] = h3 * (p * sn + 4.0 * r * s2)
        out[2, 4] = h4 * (p * cs + 8.0 * r * c2)
    else:
        # n/D by the quotient rule of :func:`div`, written out (D‴ = 0, and the numerators'
        # third and fourth derivatives vanish): the same operations in the same order, so
        # the same numbers bit for bit, without its temporaries
        m = 1.0 - t
        d0 = m * m + 2.0 * s * t * m + t * t
        d1 = -2.0 * m + 2.0 * s * (1.0 - 2.0 * t) + 2.0 * t
        d2 = 4.0 - 4.0 * s
        for j, f0, f1 in ((0, m * m, -2.0 * m), (2, t * t, 2.0 * t)):
            q0 = f0 / d0
            q1 = (f1 - q0 * d1) / d0
            q2 = (2.0 - q0 * d2 - 2.0 * q1 * d1) / d0
            q3 = (0.0 - 3.0 * q1 * d2 - 3.0 * q2 * d1) / d0
            q4 = (0.0 - 6.0 * q2 * d2 - 4.0 * q3 * d1) / d0
            out[j, 0] = q0
            out[j, 1] = q1
            out[j, 2] = q2
            out[j, 3] = q3
            out[j, 4] = q4
    for k in range(ORDER):
        out[1, k] = -out[0, k] - out[2, k]
    out[1, 0] += 1.0


@njit(cache=True, error_model="numpy")
def series_many(kind: int, t: np.ndarray, s: np.ndarray) -> np.ndarray:
    """:func:`series` for many (t, s) pairs at once: shape (len(t), 3, 5)."""
    out = np.empty((t.shape[0], 3, ORDER))
    for i in range(t.shape[0]):
        series(kind, t[i], s[i], out[i])
    return out


@njit(cache=True, inline="always", error_model="numpy")
def end_factor(kind: int, s: float, at_end: bool, buf: np.ndarray) -> float:
    """|W|/|b′|³ at t = 1 (``at_end``) or t = 0: |κ| at that end per unit of det/edge³.

    At t = 1 the tangent is b₂′(1)·(Q₂ − c) (b₀′(1) = 0 for every basis here), so
    |κ(1)| = factor·|det(e₀, e₂)|/|Q₂ − c|³; likewise at t = 0 with b₀′(0) and |Q₀ − c|.
    """
    t = 1.0 if at_end else 0.0
    series(kind, t, s, buf)
    wv = buf[0, 1] * buf[2, 2] - buf[2, 1] * buf[0, 2]
    d = buf[2, 1] if at_end else buf[0, 1]
    out: float = abs(wv) / abs(d * d * d)
    return out
