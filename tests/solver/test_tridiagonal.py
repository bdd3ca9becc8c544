import numpy as np
import pytest

from solver.tridiagonal import band_factor_solve, solve_cyclic_tridiagonal, solve_tridiagonal


def dense(lower, diag, upper, cyclic):
    n = len(diag)
    a = np.diag(diag) + np.diag(lower[1:], -1) + np.diag(upper[:-1], 1)
    if cyclic:
        a[0, n - 1] += lower[0]
        a[n - 1, 0] += upper[n - 1]
    return a


@pytest.mark.parametrize("n", [1, 2, 5, 50, 1000])
def test_tridiagonal_solver_matches_dense_solve(n):
    rng = np.random.default_rng(n)
    lower, diag, upper = rng.normal(size=(3, n))
    rhs = rng.normal(size=(n, 2))
    x = solve_tridiagonal(lower, diag, upper, rhs)
    expected = np.linalg.solve(dense(lower, diag, upper, False), rhs)
    assert np.allclose(x, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize("n", [3, 4, 7, 200])
def test_cyclic_solver_matches_dense_solve(n):
    rng = np.random.default_rng(n)
    lower, upper = rng.uniform(0.0, 1.0, size=(2, n))
    diag = 2.5 + rng.uniform(size=n)
    rhs = rng.normal(size=(n, 2))
    x = solve_cyclic_tridiagonal(lower, diag, upper, rhs)
    expected = np.linalg.solve(dense(lower, diag, upper, True), rhs)
    assert np.allclose(x, expected, rtol=1e-10, atol=1e-12)


def test_tridiagonal_pivots_when_the_diagonal_vanishes():
    # zero leading diagonal: Thomas without pivoting divides by zero here
    lower = np.array([0.0, 1.0, 1.0])
    diag = np.array([0.0, 0.0, 1.0])
    upper = np.array([1.0, 1.0, 0.0])
    rhs = np.array([[1.0], [2.0], [3.0]])
    x = solve_tridiagonal(lower, diag, upper, rhs)
    assert np.allclose(dense(lower, diag, upper, False) @ x, rhs)


def test_singular_tridiagonal_returns_nan_not_garbage():
    x = solve_tridiagonal(np.zeros(3), np.zeros(3), np.zeros(3), np.ones((3, 1)))
    assert np.all(np.isnan(x))


def _to_band(a, kl, ku):
    """``a``'s band in the storage :func:`band_factor_solve` takes (room for the fill)."""
    n = len(a)
    band = np.zeros((n, 2 * kl + ku + 1))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            band[i, j - i + kl] = a[i, j]
    return band


@pytest.mark.parametrize(("n", "kl", "ku"), [(10, 2, 3), (40, 5, 6), (60, 14, 14)])
def test_banded_solver_matches_dense_solve(n, kl, ku):
    rng = np.random.default_rng(kl)
    a = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            a[i, j] = rng.normal()
    rhs = rng.normal(size=(n, 1))
    band = _to_band(a, kl, ku)
    x = rhs.copy()
    assert band_factor_solve(band, kl, ku, x)
    assert np.allclose(x, np.linalg.solve(a, rhs), rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("seed", range(40))
def test_banded_solver_on_sparse_bands_with_row_exchanges(seed):
    """Rows whose last nonzero sits anywhere in the band, weak diagonals (row exchanges move
    and extend those ends), several right-hand sides: the tracked row ends must cover the fill."""
    rng = np.random.default_rng(1000 + seed)
    n = int(rng.integers(2, 70))
    kl, ku = int(rng.integers(1, 15)), int(rng.integers(1, 15))
    # diagonally dominant with half its band zero, then random neighbouring rows exchanged
    # (bands grow by one): well conditioned, and partial pivoting has to exchange them back
    d = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - kl + 1), min(n, i + ku)):
            if rng.random() < 0.5:
                d[i, j] = rng.normal()
        d[i, i] = 2.0 * (kl + ku)
    a = d.copy()
    i = 0
    while i < n - 1:
        if rng.random() < 0.5:
            a[[i, i + 1]] = a[[i + 1, i]]
            i += 1
        i += 1
    rhs = rng.normal(size=(n, int(rng.integers(1, 4))))
    band = _to_band(a, kl, ku)
    x = rhs.copy()
    assert band_factor_solve(band, kl, ku, x)
    assert np.allclose(a @ x, rhs, rtol=1e-10, atol=1e-10)
