"""Benchmark: converged κ-curve solves vs the paper's Algorithm 1 at 60 iterations vs libspiro.

Run: ``make bench`` (or ``.venv/bin/python bench/solver.py [--quick]``). Everything runs in
this one process on the same points: median µs per solve, iterations, and the residuals
of what each method returns. Single thread (numba kernels are serial).

Columns
-------
- ``kcurve µs``: the compiled solve (plain warm-up + Newton) to convergence, kernel only;
- ``fit µs``: the whole ``solver.fit`` (validation, solve, diagnostics measured on the curve);
- ``alg1 µs``: Algorithm 1 of [YAN21] with 60 iterations, and its residuals (vertex in
  parameter units, |κ| mismatch relative) from the same diagnostics;
- ``spiro µs``: libspiro's ``run_spiro`` (Debian ``libspiro-dev``) on the same points — a
  different interpolating spline, solved by Newton; a baseline for speed only.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import solver  # noqa: E402
from solver import local_global  # noqa: E402
from solver.points import Frame  # noqa: E402

SIZES = (10, 50, 200, 1000, 10_000)
TARGET_US = {10: 30.0, 50: 100.0, 200: 400.0}


def design_curve(n: int, closed: bool, seed: int = 0) -> np.ndarray:
    """A design-like input: a feature every few points (the test suite's long curve)."""
    rng = np.random.default_rng(seed)
    if closed:
        # a star for small n, a many-lobed flower (a lobe every 4 points) for large n
        a = np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(-0.2, 0.2, n) * 2 * np.pi / n
        if n <= 50:
            r = 1 + 0.3 * rng.uniform(-1, 1, n)
        else:
            r = 1 + 0.02 * np.sin(n / 4 * a) + 0.005 * rng.uniform(-1, 1, n)
        return np.c_[r * np.cos(a), r * np.sin(a)]
    x = np.cumsum(rng.uniform(0.8, 1.2, n))
    return np.c_[x, np.sin(x * np.pi / 2.0) * (1 + 0.2 * rng.uniform(-1, 1, n))]


def median_us(fn: Callable[[], object], budget_s: float, min_runs: int = 3, max_runs: int = 2000) -> float:
    """Median wall time of ``fn`` in µs, repeating within ``budget_s`` seconds."""
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < max_runs and (len(times) < min_runs or time.perf_counter() - start < budget_s):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e6


def kernel_solver(points: np.ndarray, closed: bool, newton: bool, max_iter: int) -> Callable[[], tuple]:
    """A closure running only the compiled solve on unit-box points (cold start each call)."""
    frame = Frame.of(points)
    unit = frame.to_unit(points)
    inner = unit if closed else unit[1:-1]
    opts = solver.Options()

    def run() -> tuple:
        c = inner.copy()
        n = len(c)
        lam = np.full(n, 0.5)
        t = np.full(n, 0.5)
        if not closed:
            lam[-1] = 1.0
        ones = np.ones(n)
        return local_global.solve(
            local_global.KAPPA, 0, ones, ones, unit, closed, c, lam, t, opts.warmup, opts.switch,
            opts.newton_attempt, opts.halvings, newton, opts.tolerance if newton else 0.0,
            opts.residual_tolerance, max_iter, 0.0,
        )  # fmt: skip

    return run


class Spiro:
    """libspiro through ctypes: ``run_spiro`` solves, ``free_spiro`` frees."""

    class CP(ctypes.Structure):
        """``spiro_cp`` of spiro.h: a point and its type."""

        _fields_ = [("x", ctypes.c_double), ("y", ctypes.c_double), ("ty", ctypes.c_char)]

    def __init__(self) -> None:
        name = ctypes.util.find_library("spiro") or "libspiro.so.1"
        self.lib = ctypes.CDLL(name)
        self.lib.run_spiro.restype = ctypes.c_void_p
        self.lib.run_spiro.argtypes = [ctypes.POINTER(self.CP), ctypes.c_int]
        self.lib.free_spiro.argtypes = [ctypes.c_void_p]

    def solver(self, points: np.ndarray, closed: bool) -> Callable[[], None]:
        """A closure solving ``points`` once (G4 points ``o``; open ends ``{`` and ``}``)."""
        n = len(points)
        arr = (self.CP * n)()
        for i, (x, y) in enumerate(points):
            ty = b"o"
            if not closed and i == 0:
                ty = b"{"
            elif not closed and i == n - 1:
                ty = b"}"
            arr[i] = self.CP(float(x), float(y), ty)

        def run() -> None:
            seg = self.lib.run_spiro(arr, n)
            if not seg:
                raise RuntimeError("libspiro failed")
            self.lib.free_spiro(seg)

        return run


def main() -> None:
    """Print the comparison table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller time budget per cell")
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    args = ap.parse_args()
    budget = 0.3 if args.quick else 1.0
    try:
        spiro: Spiro | None = Spiro()
    except OSError as exc:
        print(f"libspiro not available ({exc}); install Debian libspiro-dev for the baseline column")
        spiro = None
    solver.fit([(0, 0), (1, 1), (2, 0), (3, 1)])  # compile / load the kernels
    solver.fit([(0, 0), (1, 0), (1, 1)], closed=True)
    head = (f"{'curve':>6} {'n':>6} | {'kcurve µs':>10} {'iters':>6} {'fit µs':>10} {'conv':>5} "
            f"{'vertex':>8} {'|κ| mis':>8} | {'alg1 µs':>9} {'vertex':>8} {'|κ| mis':>8} | "
            f"{'spiro µs':>9} | {'vs spiro':>8} {'target':>8}")  # fmt: skip
    print(head)
    print("-" * len(head))
    for closed in (True, False):
        for n in args.sizes:
            pts = design_curve(n, closed)
            kind = "closed" if closed else "open"
            run = kernel_solver(pts, closed, True, solver.Options().max_iterations)
            status, iters, *_ = run()
            cell_budget = budget if n < 1000 else budget / 4
            us = median_us(run, cell_budget, min_runs=1 if n >= 10_000 else 3)
            fit_us = median_us(lambda p=pts, c=closed: solver.fit(p, c, samples=16), cell_budget, min_runs=1)
            curve = solver.fit(pts, closed, samples=16)
            d = curve.diagnostics
            alg1 = kernel_solver(pts, closed, False, 60)
            alg1_us = median_us(alg1, cell_budget, min_runs=1 if n >= 10_000 else 3)
            plain = solver.fit(pts, closed, method="plain", max_iterations=60, samples=16).diagnostics
            try:
                sp_us = median_us(spiro.solver(pts, closed), cell_budget) if spiro else float("nan")
            except RuntimeError:  # libspiro gives up on some inputs (returns NULL)
                sp_us = float("nan")
            ratio = sp_us / us if spiro else float("nan")
            target = TARGET_US.get(n)
            verdict = "" if target is None else ("met" if us <= target else f"{us / target:.1f}x")
            print(f"{kind:>6} {n:>6} | {us:>10.1f} {iters:>6} {fit_us:>10.1f} {str(d.converged):>5} "
                  f"{d.residuals['vertex']:>8.1e} {d.max_curvature_mismatch:>8.1e} | {alg1_us:>9.1f} "
                  f"{plain.residuals['vertex']:>8.1e} {plain.max_curvature_mismatch:>8.1e} | {sp_us:>9.1f} | "
                  f"{ratio:>7.2f}x {verdict:>8}")  # fmt: skip
            sys.stdout.flush()
    print("\n'vs spiro' > 1 means kcurve's converged solve is faster than libspiro's; targets are the"
          " issue's per-n budgets for a converged closed or open solve.")  # fmt: skip
    family_table(budget)


#: The family rows: name, parameters (the κ row is the baseline of the same run).
FAMILY_ROWS = [("kappa", {}), ("epsilon", {"a": 0.8}), ("epsilon-trig", {"a": 0.75}),
               ("rational", {"weights": "unit"}), ("rational", {"weights": "clamped"}),
               ("rational", {"weights": 1.5}), ("hermite", {})]  # fmt: skip


def family_table(budget: float) -> None:
    """One row per family at n = 10, 50, 200 (closed design curves): whole-fit time and residuals."""
    print("\nfamilies (closed design curves; fit µs = whole call incl. diagnostics, vs κ = time ratio)")
    head = (f"{'family':>13} {'params':>20} {'n':>4} | {'fit µs':>10} {'vs κ':>6} {'iters':>6} {'status':>18} "
            f"{'interp':>8} {'vertex':>8} {'|κ| mis':>8} {'off-peaks':>9}")  # fmt: skip
    print(head)
    print("-" * len(head))
    for n in (10, 50, 200):
        pts = design_curve(n, True)
        base = None
        for family, params in FAMILY_ROWS:
            kw = {k: ([v] * n if k == "weights" and isinstance(v, float) else v) for k, v in params.items()}
            curve = solver.fit(pts, True, family, samples=16, **kw)
            d = curve.diagnostics
            us = median_us(
                lambda f=family, k=kw, p=pts: solver.fit(p, True, f, samples=16, **k), budget, min_runs=1
            )
            base = us if base is None else base
            label = ",".join(f"{k}={v}" for k, v in params.items()) or "-"
            print(f"{family:>13} {label:>20} {n:>4} | {us:>10.1f} {us / base:>5.1f}x {d.iterations:>6} "
                  f"{d.status:>18} {d.residuals['interpolation']:>8.1e} {d.residuals['vertex']:>8.1e} "
                  f"{d.max_curvature_mismatch:>8.1e} {len(d.off_point_peaks):>9}")  # fmt: skip
            sys.stdout.flush()


if __name__ == "__main__":
    main()
