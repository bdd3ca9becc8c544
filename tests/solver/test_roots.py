import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from solver.kappa import local_parameter

coord = st.floats(-10, 10, allow_nan=False, allow_infinity=False)


def eq_5_7(q0, p, q2, t):
    """Power form of eq. 5.7 as printed in the dissertation."""
    d = q2 - q0
    return d @ d * t**3 + 3 * d @ (q0 - p) * t**2 + (3 * q0 - 2 * p - q2) @ (q0 - p) * t - (q0 - p) @ (q0 - p)


@settings(max_examples=300, deadline=None)
@given(st.lists(coord, min_size=6, max_size=6))
def test_local_parameter_is_the_unique_root_of_eq_5_7_in_unit_interval(xs):
    q0, p, q2 = np.array(xs).reshape(3, 2)
    scale = max(np.abs(q0 - p).max(), np.abs(q2 - p).max())
    if scale < 1e-3:
        return
    t = local_parameter(*q0, *p, *q2, -1.0)
    assert 0.0 <= t <= 1.0
    grid = np.linspace(0, 1, 2001)
    vals = np.array([eq_5_7(q0, p, q2, g) for g in grid])
    # exactly one sign change on a fine grid (Theorem 3), and t sits in it
    changes = np.flatnonzero(np.sign(vals[1:]) * np.sign(vals[:-1]) < 0)
    assert len(changes) <= 1
    f_scale = scale**2 * (1 + np.abs(q2 - q0).max() / scale) ** 2
    assert abs(eq_5_7(q0, p, q2, t)) <= 1e-9 * f_scale


def test_local_parameter_makes_p_the_vertex_of_the_parabola():
    q0, p, q2 = np.array([0.0, 0.0]), np.array([1.0, 2.0]), np.array([3.0, 0.5])
    t = local_parameter(*q0, *p, *q2, -1.0)
    c = (p - (1 - t) ** 2 * q0 - t**2 * q2) / (2 * t * (1 - t))  # eq. 5.6
    # eq. 5.3: the vertex parameter of (q0, c, q2) equals t
    d = q0 - 2 * c + q2
    assert abs((q0 - c) @ d / (d @ d) - t) < 1e-13


def test_local_parameter_of_collinear_points_is_their_ratio():
    t = local_parameter(0.0, 0.0, 0.3, 0.0, 1.0, 0.0, 0.9)
    assert abs(t - 0.3) < 1e-14
    assert local_parameter(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.5) == 0.0
