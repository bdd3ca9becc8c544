"""Banded and (cyclic) tridiagonal linear solvers, compiled with numba.

Every linear system of the κ-family solvers is banded: the interpolation system of
[YAN21, eq. 5.15/5.16] is (cyclic) tridiagonal, and the Newton system of the coupled
conditions is block banded. All solvers here are O(n) in time and memory and use partial
pivoting, because near boundary solutions (t_i → 0 or 1) the interpolation rows lose
diagonal dominance (../shared/DESIGN.md §3.9).

References
----------
[NR] Press et al., *Numerical Recipes*, 3rd ed., §2.4 (band-diagonal systems) and §2.7.2
(cyclic tridiagonal systems by Sherman–Morrison).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.jit import runtime_int
from solver.points import FloatArray

#: Relative pivot size below which a banded system is reported singular.
PIVOT_TOL = 1e-300


@njit(cache=True, error_model="numpy")
def band_factor_solve(band: FloatArray, kl: int, ku: int, rhs: FloatArray) -> bool:
    """Solve a banded system in place by Gaussian elimination with partial pivoting.

    ``band[i, j - i + kl]`` holds ``A[i, j]`` for ``i - kl <= j <= i + ku``; the storage
    must be ``(N, 2·kl + ku + 1)`` wide to make room for the fill that row exchanges
    create (up to ``kl + ku`` above the diagonal).

    Parameters
    ----------
    band : (N, 2·kl + ku + 1) float64 array
        Overwritten by the factorisation.
    kl, ku : int
        Lower and upper bandwidths of ``A``.
    rhs : (N, m) float64 array
        Right-hand sides; overwritten by the solution.

    Returns
    -------
    ok : bool
        False when a pivot vanished (the matrix is singular to working precision).

    Notes
    -----
    O(N·kl·(kl + ku)) time, O(N·(kl + ku)) memory [NR, §2.4]. Each row's last nonzero is
    tracked, and a pivot row is used only up to it (the skipped terms are exact zeros); the
    κ Newton systems of closed curves fill a fifth of their band. The inner loops index
    with unsigned offsets (``np.uint64``): numba then omits the negative-index wraparound,
    and LLVM vectorises them (the closed 20-point load curve's system: 14 → ~9 µs).
    """
    n = band.shape[0]
    m = rhs.shape[1]
    # rlast[i]: column of row i's last nonzero (fill from row operations moves it right)
    rlast = np.empty(n, dtype=np.int64)
    for i in range(n):
        j = min(n - 1, i + ku)
        while j > i and band[i, j - i + kl] == 0.0:
            j -= 1
        rlast[i] = j
    one = np.uint64(1)
    for k in range(n):
        last = min(n - 1, k + kl)
        piv = k
        best = abs(band[k, kl])
        for r in range(k + 1, last + 1):
            v = abs(band[r, k - r + kl])
            if v > best:
                best = v
                piv = r
        if best <= PIVOT_TOL or not np.isfinite(best):
            return False
        if piv != k:
            top = band[k]
            low = band[piv]
            a0 = np.uint64(kl)
            b0 = np.uint64(k - piv + kl)
            for q in range(np.uint64(max(rlast[k], rlast[piv]) - k) + one):
                a = top[a0 + q]
                top[a0 + q] = low[b0 + q]
                low[b0 + q] = a
            rlast[k], rlast[piv] = rlast[piv], rlast[k]
            for c in range(m):
                a = rhs[k, c]
                rhs[k, c] = rhs[piv, c]
                rhs[piv, c] = a
        pivot_row = band[k]
        src = np.uint64(kl + 1)
        count = np.uint64(rlast[k] - k)
        inv = 1.0 / pivot_row[kl]
        for r in range(k + 1, last + 1):
            f = band[r, k - r + kl] * inv
            if f == 0.0:
                continue
            band[r, k - r + kl] = 0.0
            row = band[r]
            dst = np.uint64(k + 1 - r + kl)
            for q in range(count):
                row[dst + q] -= f * pivot_row[src + q]
            if rlast[k] > rlast[r]:
                rlast[r] = rlast[k]
            for c in range(m):
                rhs[r, c] -= f * rhs[k, c]
    for k in range(n - 1, -1, -1):
        row = band[k]
        src = np.uint64(kl + 1)
        count = np.uint64(rlast[k] - k)
        inv = 1.0 / row[kl]
        for c in range(m):
            s = rhs[k, c]
            for q in range(count):
                s -= row[src + q] * rhs[np.uint64(k + 1) + q, c]
            rhs[k, c] = s * inv
    return True


@njit(cache=True, error_model="numpy")
def solve_tridiagonal(lower: FloatArray, diag: FloatArray, upper: FloatArray, rhs: FloatArray) -> FloatArray:
    """Solve a tridiagonal system for several right-hand sides.

    Row i reads ``lower[i]·x[i-1] + diag[i]·x[i] + upper[i]·x[i+1] = rhs[i]``;
    ``lower[0]`` and ``upper[n-1]`` are ignored.

    Parameters
    ----------
    lower, diag, upper : (n,) float64 arrays
    rhs : (n, m) float64 array

    Returns
    -------
    x : (n, m) float64 array
        All NaN when the matrix is singular to working precision.

    Notes
    -----
    Gaussian elimination with partial pivoting on the band (LAPACK ``gtsv``'s scheme),
    O(n) time.
    """
    n = diag.shape[0]
    band = np.zeros((n, 4))
    for i in range(n):
        if i > 0:
            band[i, 0] = lower[i]
        band[i, 1] = diag[i]
        if i < n - 1:
            band[i, 2] = upper[i]
    x = rhs.copy()
    if not band_factor_solve(band, runtime_int(1), runtime_int(1), x):
        x[:] = np.nan
    return x


@njit(cache=True, error_model="numpy")
def solve_cyclic_tridiagonal(
    lower: FloatArray, diag: FloatArray, upper: FloatArray, rhs: FloatArray
) -> FloatArray:
    """Solve a cyclic tridiagonal system for several right-hand sides.

    Row i reads ``lower[i]·x[i-1] + diag[i]·x[i] + upper[i]·x[i+1] = rhs[i]``,
    with indices taken mod n, so ``lower[0]`` and ``upper[n-1]`` are the corner terms.

    Parameters
    ----------
    lower, diag, upper : (n,) float64 arrays, n >= 3
    rhs : (n, m) float64 array

    Returns
    -------
    x : (n, m) float64 array
        All NaN when the matrix is singular to working precision.

    Notes
    -----
    Sherman–Morrison: the corners are the rank-one update u·vᵀ with
    u = (γ, 0, …, 0, upper[n-1]) and v = (1, 0, …, 0, lower[0]/γ), γ = −diag[0];
    solve the tridiagonal part for rhs and for u, then combine [NR, §2.7.2]. O(n).
    """
    n = diag.shape[0]
    gamma = -diag[0] if diag[0] != 0.0 else -1.0
    d = diag.copy()
    d[0] = diag[0] - gamma
    d[n - 1] = diag[n - 1] - lower[0] * upper[n - 1] / gamma
    m = rhs.shape[1]
    both = np.empty((n, m + 1))
    both[:, :m] = rhs
    both[:, m] = 0.0
    both[0, m] = gamma
    both[n - 1, m] = upper[n - 1]
    sol = solve_tridiagonal(lower, d, upper, both)
    z = sol[:, m]
    denom = 1.0 + z[0] + lower[0] * z[n - 1] / gamma
    x = np.empty((n, m))
    for c in range(m):
        y = sol[:, c]
        f = (y[0] + lower[0] * y[n - 1] / gamma) / denom
        for i in range(n):
            x[i, c] = y[i] - f * z[i]
    return x
