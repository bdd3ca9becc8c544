"""The benchmarks still run against the current solver API (they are not timed here)."""

import numpy as np

from bench.solver import design_curve, kernel_solver


def test_bench_kernel_runs_and_converges():
    for closed in (True, False):
        pts = design_curve(10, closed)
        status, iterations, *_ = kernel_solver(pts, closed, True, 5000)()
        assert status == 0 and iterations > 0
        assert np.all(np.isfinite(pts))
