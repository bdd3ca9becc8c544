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


def _burn_then_wait(burned, release) -> None:  # type: ignore[no-untyped-def]
    import time

    end = time.process_time() + 0.3
    while time.process_time() < end:
        pass
    burned.set()
    release.wait(30)


def test_load_bench_splits_the_cpu_of_a_process_tree_into_http_and_solve_workers():
    """bench/load.py's per-request CPU columns: a spawned leaf process counts as a solve worker."""
    import multiprocessing
    import os

    from bench.load import tree_cpu

    ctx = multiprocessing.get_context("spawn")
    burned, release = ctx.Event(), ctx.Event()
    child = ctx.Process(target=_burn_then_wait, args=(burned, release))
    http0, workers0 = tree_cpu(os.getpid())
    child.start()
    try:
        assert burned.wait(30)
        http1, workers1 = tree_cpu(os.getpid())
    finally:
        release.set()
        child.join(30)
    assert workers1 - workers0 >= 0.25  # the child's burn (clock ticks of 10 ms)
    assert http1 >= http0 > 0.0  # this process: the "server"
