"""Benchmark: Hermite span solves, the shipped solver against the bounded ``trf`` it replaced.

Run: ``.venv/bin/python bench/hermite.py [--fits N]`` (also in ``make bench``). Both run in
this process on the same seeded inputs: closed and open curves of 5–15 points with
tangent or curvature overrides at about half of their points, two in three of them gentle
(the κ-curve's own tangent turned by up to ±0.3 rad, or its |κ| scaled by 0.7–1.4, as a
designer dragging a handle) and one in three arbitrary. Most such spans are unreachable
(dissertation §7.6), which is where the old solver spent its time.

Columns per method: milliseconds per fit (median, p90, max), spans solved and failed, and
for the spans both solve whether they found the same root (a, b, λ within 1e-6).

- ``root``: ``solver.hermite._solve_span`` (MINPACK ``hybr`` in log/logit variables from
  each start, one bounded polish of the best start when none solves);
- ``trf``: the previous code, kept here as the baseline: scipy's bounded ``least_squares``
  (trf, tolerances 1e-15, its default 300 evaluations) from each start, the lowest cost kept.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import solver  # noqa: E402
from solver import hermite  # noqa: E402
from solver.segments import SegmentSet  # noqa: E402


def trf_solve_span(
    args: tuple[Any, ...], starts: list[list[float]], chord: float
) -> tuple[np.ndarray, np.ndarray, int, bool]:
    """The span solve before session 14: bounded trf from each start until one is valid."""
    p0, t0, _, p1, t1, _, _ = args
    box = (
        [hermite.MIN_ARM * chord, hermite.MIN_ARM * chord, hermite.MIN_ARM],
        [np.inf, np.inf, 1 - hermite.MIN_ARM],
    )
    sol, ok, evals = None, False, 0
    for start in starts:
        trial = least_squares(hermite._span_residual, start, args=args, bounds=box, xtol=1e-15, ftol=1e-15,
                              gtol=1e-15)  # fmt: skip
        evals += int(trial.nfev)
        solved = float(np.max(np.abs(trial.fun))) <= hermite.SPAN_TOLERANCE
        lp, rp = hermite.span_pieces(p0, t0, p1, t1, trial.x)
        good = solved and hermite.monotone(lp, from_start=True) and hermite.monotone(rp, from_start=False)
        if sol is None or good or (not ok and trial.cost < sol.cost):
            sol, ok = trial, good
        if good:
            break
    assert sol is not None
    return sol.x, sol.fun, evals, ok


def inputs(count: int, seed: int = 11) -> list[tuple[list[list[float]], bool, list[Any], list[Any]]]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        n, closed = int(rng.integers(5, 16)), bool(rng.integers(0, 2))
        t = np.sort(rng.uniform(0, 2 * np.pi, n))
        r = 1 + 0.3 * rng.uniform(-1, 1, n)
        pts = (
            np.column_stack([r * np.cos(t), r * np.sin(t)])
            if closed
            else np.cumsum(rng.normal(size=(n, 2)), axis=0)
        )
        base = solver.fit(pts.tolist(), closed=closed)
        ss = SegmentSet(base.controls)
        tangents: list[float | None] = [None] * n
        curvatures: list[float | None] = [None] * n
        for i in range(0 if closed else 1, n if closed else n - 1):
            if rng.random() >= 0.5:
                continue
            seg, at = np.array([base.segment_of_point[i]]), np.array([base.t_of_point[i]])
            if k % 3:  # gentle: near the κ-curve's own values
                if rng.random() < 0.5:
                    v = ss.tangent(seg, at)[0]
                    tangents[i] = float(np.arctan2(v[1], v[0]) + rng.uniform(-0.3, 0.3))
                else:
                    curvatures[i] = float(abs(ss.curvature(seg, at)[0]) * rng.uniform(0.7, 1.4))
            elif rng.random() < 0.5:
                tangents[i] = float(rng.uniform(-np.pi, np.pi))
            else:
                curvatures[i] = float(rng.uniform(0.1, 5.0))
        out.append((pts.tolist(), closed, tangents, curvatures))
    return out


def run(cases: list[Any]) -> tuple[list[float], list[list[tuple[np.ndarray, bool]]]]:
    """Milliseconds per fit, and per fit the (x, valid) of each solved-for span."""
    times, spans = [], []
    original = hermite._solve_span
    for pts, closed, tangents, curvatures in cases:
        got: list[tuple[np.ndarray, bool]] = []

        def spy(args: Any, starts: Any, chord: float, _got: list[Any] = got) -> Any:
            x, fun, evals, ok = SOLVE(args, starts, chord)
            _got.append((np.asarray(x), ok))
            return x, fun, evals, ok

        hermite._solve_span = spy
        try:
            t0 = time.perf_counter()
            solver.fit(pts, closed=closed, family="hermite", tangents=tangents, curvatures=curvatures)
            times.append((time.perf_counter() - t0) * 1e3)
        finally:
            hermite._solve_span = original
        spans.append(got)
    return times, spans


SOLVE = hermite._solve_span


def main() -> None:
    global SOLVE
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fits", type=int, default=12, help="number of seeded inputs (default 12)")
    cases = inputs(ap.parse_args().fits)
    solver.fit(cases[0][0], closed=cases[0][1], family="hermite", tangents=cases[0][2])  # warm (numba)
    results = {}
    for name, fn in (("root", hermite._solve_span), ("trf", trf_solve_span)):
        SOLVE = fn
        results[name] = run(cases)
    print(f"{len(cases)} Hermite fits (seeded), same inputs for both methods")
    print(f"{'method':8} {'median ms':>10} {'p90 ms':>8} {'max ms':>8} {'spans solved':>13} {'failed':>7} "
          f"{'fits with a failed span':>24}")  # fmt: skip
    for name, (times, spans) in results.items():
        flat = [ok for fit in spans for _, ok in fit]
        failing = sum(not all(ok for _, ok in fit) for fit in spans)
        print(f"{name:8} {statistics.median(times):10.1f} {np.percentile(times, 90):8.1f} {max(times):8.1f} "
              f"{sum(flat):13d} {len(flat) - sum(flat):7d} {failing:24d}")  # fmt: skip
    (t_new, s_new), (t_old, s_old) = results["root"], results["trf"]
    pairs = [(a, b) for fa, fb in zip(s_new, s_old, strict=True) for a, b in zip(fa, fb, strict=True)]
    both = [(a, b) for a, b in pairs if a[1] and b[1]]
    same = sum(np.allclose(a[0], b[0], rtol=1e-6, atol=1e-9) for a, b in both)
    only_new = sum(a[1] and not b[1] for a, b in pairs)
    only_old = sum(b[1] and not a[1] for a, b in pairs)
    print(
        f"spans solved by both: {len(both)}, at the same root: {same}; only root: {only_new}, only trf: {only_old}"
    )
    print(
        f"total time: root {sum(t_new) / 1e3:.2f} s, trf {sum(t_old) / 1e3:.2f} s (x{sum(t_old) / max(sum(t_new), 1e-9):.0f})"
    )


if __name__ == "__main__":
    main()
