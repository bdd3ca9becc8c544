"""Vectorize fuzz: seeded random images and options, in process; exceptions and the slowest runs.

Each image is one of: blank, full, noise, a checkerboard, random lines, random text, random
filled polygons, random circles (sizes 16–160 px a side), drawn with OpenCV, optionally
blurred; each run draws every ``VectorizeOptions`` field at random within the API's limits
(``service/schemas.py`` ``VectorizeQuery``). It prints any exception (an answer the service
would turn into a 500) with its image and options, the count and worst of runs over
``--slow`` seconds, and the total time. Results differ between code versions only where
the code does: the same seed gives the same images and options. The runs start after the
service's worker warm-up (``service.runtime.warm``), as a request does: with only a blank
image before them, the first centreline run (image 16 of seed 21, 0.1 s warm) took 19.9 s of
imports and kernel compiles and was listed as the fourth slowest.

Each run's ``ink`` (``dark``, ``light`` or ``auto``) comes from a second generator of the
same seed, so that the images and the other options are those of the seed before ``ink``
was drawn: a ``light`` run traces the inverted image (light ink on a dark ground), an
``auto`` run the image or its inverse at even odds.
Its ``width_tolerance`` comes from a third (0 a fifth of the time, the default 0.2 two
fifths, else uniform in 0–10), for the same reason, and ``flatten`` from a fourth (true a
quarter of the time).

Runs with ``simplify`` have the service's time budget (``--simplify-budget``, by default
the service's ``KCURVE_SIMPLIFY_BUDGET``, 10 s unless set; 0: none), as a request would; the summary counts the
runs it stopped. Every run has the fit's budget too (``--fit-budget``, the service's
``KCURVE_FIT_BUDGET``, 15 s unless set; 0: none), and the summary counts the runs it stopped.

Run: ``.venv/bin/python bench/vectorize_fuzz.py [--count 700] [--seed 21] [--slow 2.0] [--width-tolerance W]``.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from dataclasses import asdict, replace
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from service.runtime import warm  # noqa: E402
from service.settings import Settings  # noqa: E402
from solver.raster.pipeline import VectorizeOptions, vectorize  # noqa: E402

KINDS = ("blank", "full", "noise", "checker", "lines", "text", "polygons", "circles")
FAMILIES = ("kappa", "epsilon", "epsilon-trig", "rational")
INKS = ("dark", "light", "auto")


def image(rng: np.random.Generator) -> tuple[str, np.ndarray]:
    """A random gray image (ink dark) and its kind."""
    kind = str(rng.choice(KINDS))
    h, w = (int(v) for v in rng.integers(16, 161, 2))
    img = np.full((h, w), 255, np.uint8)
    if kind == "full":
        img[:] = 0
    elif kind == "noise":
        img = rng.integers(0, 256, (h, w)).astype(np.uint8)
    elif kind == "checker":
        cell = int(rng.integers(1, 12))
        yy, xx = np.mgrid[0:h, 0:w]
        img = np.where(((yy // cell) + (xx // cell)) % 2 == 0, 0, 255).astype(np.uint8)
    elif kind == "lines":
        for _ in range(int(rng.integers(1, 8))):
            p, q = rng.integers(0, [w, h], 2), rng.integers(0, [w, h], 2)
            cv2.line(img, (int(p[0]), int(p[1])), (int(q[0]), int(q[1])), 0, int(rng.integers(1, 9)), cv2.LINE_AA)
    elif kind == "text":
        for _ in range(int(rng.integers(1, 4))):
            text = "".join(rng.choice(list("abcdefghijklmnopqrstuvwxyz0123456789@&"), int(rng.integers(1, 6))))
            org = (int(rng.integers(0, w)), int(rng.integers(8, h + 1)))
            cv2.putText(img, text, org, int(rng.integers(0, 8)), float(rng.uniform(0.3, 2.0)), 0,
                        int(rng.integers(1, 4)), cv2.LINE_AA)  # fmt: skip
    elif kind == "polygons":
        for _ in range(int(rng.integers(1, 5))):
            pts = rng.integers(0, [w, h], (int(rng.integers(3, 9)), 2)).astype(np.int32)
            cv2.fillPoly(img, [pts], 0, cv2.LINE_AA)
    elif kind == "circles":
        for _ in range(int(rng.integers(1, 5))):
            c = rng.integers(0, [w, h], 2)
            r = int(rng.integers(2, max(3, min(h, w) // 2)))
            cv2.circle(img, (int(c[0]), int(c[1])), r, 0, int(rng.choice([-1, 1, 2, 4, 8])), cv2.LINE_AA)
    if rng.random() < 0.3:
        img = cv2.GaussianBlur(img, (0, 0), float(rng.uniform(0.5, 2.0)))
    return kind, img


def options(rng: np.random.Generator) -> VectorizeOptions:
    """Random options within the API's limits."""
    return VectorizeOptions(
        mode=str(rng.choice(["outline", "centerline", "auto"])),
        threshold=None if rng.random() < 0.7 else int(rng.integers(1, 256)),
        speckle=int(rng.choice([0, 1, 4, 16, 100])),
        smoothing=float(rng.uniform(0.05, 2.0)),
        corner_sensitivity=float(rng.uniform(0.0, 1.0)),
        detector=str(rng.choice(["classical", "learned"])),
        family=str(rng.choice(FAMILIES)),
        tolerance=float(np.exp(rng.uniform(np.log(0.1), np.log(5.0)))),
        simplify=bool(rng.random() < 0.3),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=700)
    ap.add_argument("--seed", type=int, default=21)
    ap.add_argument("--slow", type=float, default=2.0, help="seconds: runs over this are listed")
    ap.add_argument("--simplify-budget", type=float, default=Settings().simplify_budget,
                    help="seconds: simplify's time budget, as the service's (KCURVE_SIMPLIFY_BUDGET); 0: none")  # fmt: skip
    ap.add_argument("--fit-budget", type=float, default=Settings().fit_budget,
                    help="seconds: the fit's time budget, as the service's (KCURVE_FIT_BUDGET); 0: none")  # fmt: skip
    ap.add_argument("--width-tolerance", type=float, default=None,
                    help="every run's width_tolerance (default: drawn; 0 compares with the code before session 40)")  # fmt: skip
    args = ap.parse_args()
    budget = args.simplify_budget or None
    fit_budget = args.fit_budget or None
    rng = np.random.default_rng(args.seed)
    ink_rng = np.random.default_rng([args.seed, 1])
    width_rng = np.random.default_rng([args.seed, 2])  # width_tolerance: 0, the default, or up to 10
    flatten_rng = np.random.default_rng([args.seed, 3])
    warm()  # what a service worker loads before its first request (modules, kernels, model), untimed
    slow: list[tuple[float, int, str, tuple[int, int], VectorizeOptions]] = []
    errors = stopped = fit_stopped = 0
    total = time.perf_counter()
    for k in range(args.count):
        kind, img = image(rng)
        ink = str(ink_rng.choice(INKS))
        if ink == "light" or (ink == "auto" and ink_rng.random() < 0.5):
            img = 255 - img
        pick = width_rng.random()
        width_tolerance = 0.0 if pick < 0.2 else 0.2 if pick < 0.6 else float(width_rng.uniform(0.0, 10.0))
        if args.width_tolerance is not None:
            width_tolerance = args.width_tolerance
        opts = replace(options(rng), simplify_budget=budget, fit_budget=fit_budget, ink=ink,
                       width_tolerance=width_tolerance, flatten=bool(flatten_rng.random() < 0.25))  # fmt: skip
        t = time.perf_counter()
        result = None
        try:
            result = vectorize(img, opts)
        except ValueError:
            pass  # an answer the service gives as 4xx (the component limit)
        except Exception:  # noqa: BLE001 - every other exception is a finding
            errors += 1
            print(f"[{k}] {kind} {img.shape}: {asdict(opts)}\n{traceback.format_exc()}", flush=True)
        took = time.perf_counter() - t
        stopped += bool(result and result["simplify_stopped"])
        fit_stopped += bool(result and result["fit_stopped"])
        if took > args.slow:
            slow.append((took, k, kind, img.shape, opts))
        if (k + 1) % 100 == 0:
            print(f"  {k + 1} images, {time.perf_counter() - total:.0f} s", flush=True)
    print(f"{args.count} images (seed {args.seed}) in {time.perf_counter() - total:.1f} s: "
          f"{errors} exceptions, {len(slow)} runs over {args.slow:g} s, {stopped} simplify runs stopped at "
          f"the {args.simplify_budget:g} s budget, {fit_stopped} fits stopped at the {args.fit_budget:g} s budget")  # fmt: skip
    for took, k, kind, shape, opts in sorted(slow, key=lambda s: -s[0])[:10]:
        print(f"  {took:6.2f} s  [{k}] {kind} {shape[1]} x {shape[0]}: family {opts.family}, mode {opts.mode}, "
              f"tolerance {opts.tolerance:.3g} (width_tolerance {opts.width_tolerance:.3g}), simplify {opts.simplify}, "
              f"detector {opts.detector}, ink {opts.ink}, flatten {opts.flatten}")  # fmt: skip


if __name__ == "__main__":
    main()
