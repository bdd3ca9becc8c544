"""The basis series of :mod:`solver.bases` against their definitions and their own derivatives."""

import numpy as np
import pytest

from solver import bases

KINDS = {"quadratic": bases.QUADRATIC, "epsilon": bases.EPSILON, "trig": bases.TRIG, "rational": bases.RATIONAL}
SHAPE = {"quadratic": (0.5, 0.5), "epsilon": (2 / 3, 0.99), "trig": (0.5, 0.99), "rational": (0.05, 5.0)}


def definition(kind: str, t: np.ndarray, s: np.ndarray) -> np.ndarray:
    """b0, b1, b2 straight from the formulas of the module docstring ([MIU21] eq. 2, 17; [YAN21] eq. 4.6)."""
    m = 1 - t
    if kind == "quadratic":
        b0, b2 = m**2, t**2
    elif kind == "epsilon":
        b0, b2 = m**3 + 3 * m**2 * t * (1 - s), t**3 + 3 * m * t**2 * (1 - s)
    elif kind == "trig":
        sn, cs = np.sin(np.pi * t / 2), np.cos(np.pi * t / 2)
        u, v, w = 1 - sn, sn + cs - 1, 1 - cs
        b0 = u**2 + 2 * (1 - s) * u * (v + w)
        b2 = w**2 + 2 * (1 - s) * w * (u + v)
        assert np.allclose(2 * s * v * (u + w) + 4 * s * u * w, 1 - b0 - b2, atol=1e-14)
    else:
        d = m**2 + 2 * s * t * m + t**2
        b0, b2 = m**2 / d, t**2 / d
    return np.stack([b0, 1 - b0 - b2, b2], axis=1)


@pytest.mark.parametrize("kind", KINDS)
def test_series_values_are_the_bases_definitions(kind):
    rng = np.random.default_rng(3)
    t = np.concatenate([[0.0, 1.0, 0.5], rng.uniform(0, 1, 500)])
    s = rng.uniform(*SHAPE[kind], len(t))
    got = bases.series_many(KINDS[kind], t, s)
    assert np.allclose(got[:, :, 0], definition(kind, t, s), rtol=0, atol=2e-15)


@pytest.mark.parametrize("kind", KINDS)
def test_each_derivative_is_the_derivative_of_the_one_below(kind):
    rng = np.random.default_rng(4)
    t = rng.uniform(0.01, 0.99, 300)
    s = rng.uniform(*SHAPE[kind], len(t))
    h = 1e-5
    hi = bases.series_many(KINDS[kind], t + h, s)
    lo = bases.series_many(KINDS[kind], t - h, s)
    got = bases.series_many(KINDS[kind], t, s)
    fd = (hi[:, :, :-1] - lo[:, :, :-1]) / (2 * h)
    scale = 1 + np.abs(got[:, :, 1:])
    assert (np.abs(fd - got[:, :, 1:]) / scale).max() <= 1e-7


def test_rational_series_is_the_quotient_rule_bit_for_bit():
    # written out without temporaries (session 20); the generic quotient rule gives the same numbers
    rng = np.random.default_rng(5)
    for t, w in zip(rng.uniform(0, 1, 200), rng.uniform(0.05, 5, 200), strict=True):
        m = 1 - t
        d = np.array([m * m + 2 * w * t * m + t * t, -2 * m + 2 * w * (1 - 2 * t) + 2 * t, 4 - 4 * w, 0, 0])
        want = np.empty((2, 5))
        bases.div(np.array([m * m, -2 * m, 2, 0, 0]), d, want[0])
        bases.div(np.array([t * t, 2 * t, 2, 0, 0]), d, want[1])
        got = bases.series_many(bases.RATIONAL, np.array([t]), np.array([w]))[0]
        assert np.array_equal(got[[0, 2]], want)


@pytest.mark.parametrize("kind", KINDS)
def test_series_ends_are_exact(kind):
    # r(0) = Q0 and r(1) = Q2 to the last bit: the curve passes its joins exactly
    s = np.array([np.mean(SHAPE[kind])] * 2)
    got = bases.series_many(KINDS[kind], np.array([0.0, 1.0]), s)[:, :, 0]
    assert got.tolist() == [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]


@pytest.mark.parametrize("kind", [bases.EPSILON, bases.TRIG, bases.RATIONAL])
def test_point_residual_is_point_rows_residual_and_scale_bit_for_bit(kind):
    # the merit's residual-only path (session 21) must judge steps exactly as the rows do
    from solver import generic

    rng = np.random.default_rng(kind)
    for _ in range(2000):
        cm, c0, cp, p = (rng.normal(size=2) for _ in range(4))
        lm, l0, t = rng.uniform(0.01, 0.99, 3)
        s = rng.uniform(0.3, 3.0) if kind == bases.RATIONAL else rng.uniform(0.55, 0.95)
        rows, alone = np.empty(3), np.full(3, np.nan)
        _, scale = generic.point_rows(kind, s, cm, c0, cp, lm, l0, t, p, rows, np.empty((3, 9)), np.empty(3))
        assert generic.point_residual(kind, s, cm, c0, cp, lm, l0, t, p, alone) == scale
        assert np.array_equal(alone, rows)


@pytest.mark.parametrize("rule", ["half-angle", "min-eccentricity", "clamped"])
def test_automatic_weight_residuals_are_their_rows_bit_for_bit(rule):
    from solver import rational
    from solver.fitting import WEIGHT_RULES

    mode = WEIGHT_RULES[rule]
    rng = np.random.default_rng(len(rule))
    for _ in range(2000):
        cm, c0, cp, cpp, p = (rng.normal(size=2) for _ in range(5))
        lm, l0, lp, t = rng.uniform(0.01, 0.99, 4)
        mu0, mu1 = rng.uniform(0.5, 2.0, 2)
        rows, alone = np.empty(3), np.full(3, np.nan)
        _, scale = rational.point_rows_auto(mode, mu0, cm, c0, cp, lm, l0, t, p, rows, np.empty((3, 9)), np.empty(3))
        assert rational.point_residual_auto(mode, mu0, cm, c0, cp, lm, l0, t, p, alone) == scale
        assert np.array_equal(alone, rows)
        full = rational.join_row_auto(mode, mu0, mu1, cm, c0, cp, cpp, lm, l0, lp, np.empty(12))
        assert rational.join_residual_auto(mode, mu0, mu1, cm, c0, cp, cpp, lm, l0, lp) == full
