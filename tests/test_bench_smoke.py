"""The benchmarks still run against the current solver API (they are not timed here)."""

import numpy as np

from bench.solver import design_curve, kernel_solver


def test_bench_kernel_runs_and_converges():
    for closed in (True, False):
        pts = design_curve(10, closed)
        status, iterations, *_ = kernel_solver(pts, closed, True, 5000)()
        assert status == 0 and iterations > 0
        assert np.all(np.isfinite(pts))


def test_vectorize_bench_measures_a_known_svg_exactly():
    """The bench's metric on an SVG square that is the image's ink: IoU 1, boundary error ~0."""
    from bench.vectorize import measure

    gray = np.full((40, 40), 255, np.uint8)
    gray[10:30, 10:30] = 0
    svg = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 40 40"><path d="M 10 10 L 30 10 L 30 30 L 10 30 Z"/></svg>'
    m = measure(svg, gray)
    assert m["segments"] == 4 and m["iou"] == 1.0
    assert m["mean"] < 0.1
    shifted = svg.replace("M 10 10 L 30 10 L 30 30 L 10 30", "M 11 10 L 31 10 L 31 30 L 11 30")
    assert measure(shifted, gray)["mean"] > 0.3
