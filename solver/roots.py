"""Real roots in [0, 1] of polynomials given in Bernstein form, compiled with numba."""

from __future__ import annotations

from numba import njit

#: Step (and bracket width) at which the safeguarded Newton iteration stops, in parameter
#: units: a few ulps of 1, below which rounding makes the steps noise.
ROOT_TOL = 4e-16
#: Iteration cap of the safeguarded Newton iteration; bisection alone needs 54.
ROOT_MAX_ITER = 100
#: |f| at or below this multiple of the largest coefficient is a root to working precision.
ROOT_NOISE = 1e-15


@njit(cache=True, inline="always", error_model="numpy")
def cubic_bernstein(b0: float, b1: float, b2: float, b3: float, t: float) -> tuple[float, float]:
    """Value and derivative of ``Σ bₖ·C(3,k)·tᵏ(1−t)³⁻ᵏ`` at ``t``."""
    s = 1.0 - t
    f = b0 * s * s * s + 3.0 * b1 * s * s * t + 3.0 * b2 * s * t * t + b3 * t * t * t
    df = 3.0 * ((b1 - b0) * s * s + 2.0 * (b2 - b1) * s * t + (b3 - b2) * t * t)
    return f, df


@njit(cache=True, error_model="numpy")
def cubic_root_unit(b0: float, b1: float, b2: float, b3: float, guess: float) -> float:
    """Return the root in [0, 1] of a cubic in Bernstein form with ``b0 <= 0 <= b3``.

    Parameters
    ----------
    b0, b1, b2, b3 : float
        Bernstein coefficients; the caller guarantees a sign change over [0, 1] and a single
        root there (as [YAN21, Theorem 3] does for eq. 5.7).
    guess : float
        Starting point in [0, 1].

    Returns
    -------
    t : float
        The root, to ``ROOT_TOL``.

    Notes
    -----
    Newton's method inside a shrinking bracket, falling back to bisection whenever a step
    would leave the bracket; it cannot fail and needs 3 to 6 steps on typical input.
    """
    if b0 == 0.0:
        return 0.0
    if b3 == 0.0:
        return 1.0
    lo = 0.0
    hi = 1.0
    t = min(max(guess, 0.0), 1.0)
    # below this |f| the value is rounding noise: further steps only creep by ulps
    floor = ROOT_NOISE * max(abs(b0), abs(b1), abs(b2), abs(b3))
    for _ in range(ROOT_MAX_ITER):
        f, df = cubic_bernstein(b0, b1, b2, b3, t)
        if abs(f) <= floor:
            return t
        if f < 0.0:
            lo = t
        else:
            hi = t
        step_ok = df != 0.0
        tn = t - f / df if step_ok else 0.5 * (lo + hi)
        if not (lo < tn < hi):
            tn = 0.5 * (lo + hi)
        if abs(tn - t) <= ROOT_TOL or hi - lo <= ROOT_TOL:
            return tn
        t = tn
    return t
