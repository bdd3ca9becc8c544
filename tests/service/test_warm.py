"""The start-up warm-up compiles every numba kernel that requests reach.

The container's root filesystem is read-only, so a kernel that :func:`service.runtime.warm`
does not reach is compiled by every worker on its first request that needs it (the
``simplify`` polish took ~15 s so, until session 16).
"""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
from numba.core.registry import CPUDispatcher

import solver
from service.runtime import WARM_FAMILIES, warm
from solver.raster.pipeline import VectorizeOptions, vectorize
from tests.conftest import ROOT, SHARED


def _signatures() -> dict[str, int]:
    """Every compiled-function dispatcher of the solver's modules: how many signatures it has."""
    out = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith("solver") or module is None:
            continue
        for attr, value in vars(module).items():
            if isinstance(value, CPUDispatcher):
                out[f"{name}.{attr}"] = len(value.signatures)
    return out


def test_requests_after_the_warm_up_compile_nothing():
    # in a fresh interpreter: in this one, earlier tests may have compiled what warm() misses
    done = subprocess.run([sys.executable, "-c", "from tests.service.test_warm import check; check()"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]


def check() -> None:
    """warm(), then requests of every kind: no kernel may gain a compiled signature."""
    warm()
    before = _signatures()
    gray = cv2.imread(str(SHARED / "raster-samples" / "syn_wobbly_loop.png"), cv2.IMREAD_GRAYSCALE)
    assert gray is not None
    # simplify on a 64-point closed piece: the prune, the polish's dense and sparse steps
    vectorize(gray, VectorizeOptions(mode="outline", simplify=True))
    vectorize(gray, VectorizeOptions(mode="centerline", detector="learned"))
    small = cv2.resize(gray, None, fx=0.4, fy=0.4, interpolation=cv2.INTER_AREA)
    vectorize(small, VectorizeOptions(mode="outline", family="epsilon-trig", simplify=True))
    t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = np.column_stack([np.cos(t), np.sin(t)]) * (1 + 0.2 * np.sin(3 * t))[:, None]
    for family, extra in WARM_FAMILIES:
        options = {k: v for k, v in extra.items() if k not in ("weights", "tangents")}
        solver.fit(ring, closed=True, family=family, **options).to_json("cubic")
    # the Python refinement and simplify, where the compiled code hands a piece back (a
    # checkerboard's `auto` simplify reached the Python polish's kernels after the warm-up)
    from solver.raster import fit as raster_fit

    with raster_fit.python_code():
        vectorize(gray, VectorizeOptions(mode="outline", simplify=True))
    # a rational fit whose Newton solve fails: the least-squares fallback (fuzz seed 28, image
    # 71, had compiled its dense system for ~8 s after the warm-up)
    from solver import fitting

    calls = []
    real = fitting._least_squares_fallback

    def spy(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    fitting._least_squares_fallback = spy
    try:
        pts = [[38.9, 13.5], [72.1, 52.5], [31.0, 48.6], [88.9, 93.4], [35.8, 57.2], [32.2, 59.4], [33.8, 39.2],
               [89.0, 22.7], [62.3, 8.4]]  # fmt: skip
        weights = [0.78, 0.75, 0.37, 0.81, 0.24, 0.44, 0.31, 0.52, 0.76]
        solver.fit(pts, closed=True, family="rational", weights=weights).to_json("native")
    finally:
        fitting._least_squares_fallback = real
    assert calls, "the rational fit did not reach the least-squares fallback"
    after = _signatures()
    compiled = {k: (before.get(k, 0), n) for k, n in after.items() if n > before.get(k, 0)}
    assert not compiled, f"compiled after the warm-up (signatures before, after): {compiled}"
    assert len(before) > 50  # the check sees the solver's kernels
