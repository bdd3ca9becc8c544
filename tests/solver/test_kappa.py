import numpy as np
import pytest

from solver import bezier
from solver.kappa import join_areas, join_ratio, join_row, point_rows


def segment(c_prev, c, c_next, lam_prev, lam):
    q0 = (1 - lam_prev) * c_prev + lam_prev * c
    q1 = (1 - lam) * c + lam * c_next
    return np.array([q0, c, q1])


@pytest.mark.parametrize("seed", range(5))
def test_eq_5_13_makes_curvature_magnitude_continuous_at_the_join(seed):
    rng = np.random.default_rng(seed)
    cm, c0, cp, cpp = rng.uniform(-1, 1, size=(4, 2))
    lm, lp = rng.uniform(0.1, 0.9, size=2)
    s0, s1 = join_areas(cm, c0, cp, cpp)
    lam = join_ratio(s0, s1, lm, lp, 1.0, 1.0)
    assert 0 < lam < 1
    left = segment(cm, c0, cp, lm, lam)
    right = segment(c0, cp, cpp, lam, lp)
    k_end = bezier.curvature(left[None], np.array([[1.0]]))[0, 0]
    k_start = bezier.curvature(right[None], np.array([[0.0]]))[0, 0]
    assert abs(abs(k_end) - abs(k_start)) <= 1e-12 * max(abs(k_end), abs(k_start))
    assert np.allclose(left[2], right[0])  # G0 by construction (eq. 5.4)


def test_eq_5_13_on_a_straight_stretch_is_one_half():
    p = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    s0, s1 = join_areas(*p)
    assert join_ratio(s0, s1, 0.5, 0.5, 1.0, 1.0) == 0.5


def numeric_jacobian(f, x, h=1e-7):
    cols = []
    for j in range(len(x)):
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        cols.append((f(xp) - f(xm)) / (2 * h))
    return np.array(cols).T


@pytest.mark.parametrize("seed", range(4))
def test_point_rows_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-1, 1, 2)
    x0 = np.concatenate(
        [rng.uniform(-1, 1, 2), [0.3], rng.uniform(-1, 1, 2), [0.6], rng.uniform(-1, 1, 2), [0.0, 0.4]]
    )

    def rows(x):
        res, jac, jt = np.empty(3), np.empty((3, 9)), np.empty(3)
        point_rows(x[0:2], x[3:5], x[6:8], x[2], x[5], x[9], p, res, jac, jt)
        return res.copy(), jac.copy(), jt.copy()

    _, jac, jt = rows(x0)
    num = numeric_jacobian(lambda x: rows(x)[0], x0)
    assert np.allclose(jac, num[:, :9], atol=1e-6)
    assert np.allclose(jt, num[:, 9], atol=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_join_row_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(10 + seed)
    x0 = np.concatenate(
        [
            rng.uniform(-1, 1, 2),
            [0.3],
            rng.uniform(-1, 1, 2),
            [0.6],
            rng.uniform(-1, 1, 2),
            [0.45],
            rng.uniform(-1, 1, 2),
            [0.0],
        ]
    )

    def row(x):
        jac = np.empty(12)
        r, _ = join_row(x[0:2], x[3:5], x[6:8], x[9:11], x[2], x[5], x[8], 1.0, 1.0, jac)
        return np.array([r]), jac.copy()

    _, jac = row(x0)
    num = numeric_jacobian(lambda x: row(x)[0], x0)[0]
    assert np.allclose(jac, num, atol=1e-6)


def test_vertex_returned_by_point_rows_is_eq_4_5():
    c = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 0.0]])
    res, jac, jt = np.empty(3), np.empty((3, 9)), np.empty(3)
    # with λ_{k−1} = 0 and λ_k = 1 the segment's ends are c_{k−1} and c_{k+1}
    vertex, _ = point_rows(c[0], c[1], c[2], 0.0, 1.0, 0.25, np.zeros(2), res, jac, jt)
    q0, q1, q2 = c
    d = q0 - 2 * q1 + q2
    assert abs(vertex - (q0 - q1) @ d / (d @ d)) < 1e-14
