"""Process-wide resources: settings, the solve pool, admission slots, readiness.

Solves run in a pool of worker processes (``KCURVE_EXECUTOR=process``, the default;
:mod:`service.pool`; ``thread`` keeps them in this process): CPU-bound work does not hold
the event loop's GIL, and a worker that dies (killed, out of memory) costs only its own
request, answered 503 ``worker-lost``, while a replacement starts. Each worker warms up
when it starts (the numba kernels from their cache, the vectorizer and the learned model);
``/readyz`` says ready once every worker has.
"""

from __future__ import annotations

import asyncio
import logging
import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, TypeVar

import solver
from service.limits import SolveSlots
from service.observability import CAPACITY
from service.pool import WorkerDied, WorkerPool
from service.problems import WorkerLost
from service.settings import Settings

log = logging.getLogger("kcurve")
T = TypeVar("T")


#: The families (and options) :func:`warm` fits once each: every basis kernel and export.
WARM_FAMILIES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("rational", {}),
    ("rational", {"weights": [1.5, 0.8, 1.2, 1.0]}),
    ("epsilon", {"a": 0.8}),
    ("epsilon-trig", {}),
    ("hermite", {"tangents": [0.0, None, None, None]}),
)


def warm() -> None:
    """Compile (or load from cache) the numba kernels, the vectorizer and the learned model."""
    import numpy as np

    from solver.raster import fit as raster_fit
    from solver.raster.pipeline import VectorizeOptions, vectorize

    first = solver.fit([(-1, 0), (0, 1), (1, 0), (2, 1)])
    solver.fit([(-1, 0), (0, 1.1), (1, 0), (2, 1)], state=first.state)  # a warm start (a drag)
    solver.fit([(0, 0), (1, 0), (1, 1), (0, 1)], closed=True)
    # every family and its export, so that no first request compiles (a trig curve's SVG
    # alone took ~6 s of compiling on its first call)
    square = [(0, 0), (1, 0.1), (1.1, 1), (0, 0.9)]
    for family, extra in WARM_FAMILIES:
        curve = solver.fit(square, closed=True, family=family, **extra)
        curve.to_json("native")
        curve.to_json("cubic")
    img = np.full((64, 128), 255, np.uint8)
    img[8:56, 8:56] = 0
    img[24:40, 24:40] = 255
    yy, xx = np.mgrid[0:64, 0:128]
    r = np.hypot(xx - 96, yy - 32)
    img[(r > 18) & (r < 22)] = 0
    vectorize(img, VectorizeOptions(mode="auto"))
    # simplify's prune and polish: without them the first simplify request compiled for ~15 s
    # in every worker (the image's root filesystem is read-only, so nothing is cached there);
    # the sparse polish's normal equations (pieces of more than POLISH_DENSE / 2 points, which
    # this image has not) directly
    vectorize(img, VectorizeOptions(mode="outline", simplify=True))
    # the other families' loop: their fast refits and windowed distances
    vectorize(img, VectorizeOptions(mode="outline", family="epsilon-trig"))
    raster_fit._normal_equations(np.zeros(1, np.int64), np.zeros(1, np.int64), np.ones(1), np.ones(1), 1)
    # the Python refinement, removals and polish, which only a piece the compiled code hands back
    # reaches (collinear points, a solve that does not converge): its kernels (the refit, the
    # implicit-function Jacobian, the offsets' Jacobian, the LM steps) had compiled at such a
    # request after the warm-up (session 29: a checkerboard's `auto` simplify)
    with raster_fit.python_code():
        vectorize(img, VectorizeOptions(mode="outline", simplify=True))
    raster_fit._lm_step(np.eye(2), np.ones(2), np.zeros(2), -np.ones(2), np.ones(2), 1.0, 0.0)
    raster_fit._dot(np.ones(2), np.ones(2))
    raster_fit._matvec(np.eye(2), np.ones(2))
    raster_fit._trace_gaps(np.zeros((4, 2)), np.zeros((1, 2)), np.zeros(1, np.int64), True)
    # the bounded least-squares fallback of a non-κ solve that Newton did not converge (its
    # dense system, row scales and the automatic weights' rows): a rational vectorize reached it
    # after the warm-up and compiled for ~8 s in every worker (session 29)
    from solver import bases, fitting, rational
    from solver.options import Options

    ring = np.array(square, dtype=np.float64)
    for mode in (rational.FIXED, rational.CLAMPED):
        fitting._least_squares_fallback(bases.RATIONAL, mode, np.ones(4), np.full(4, 1.01), ring, True, ring.copy(),
                                        np.full(4, 0.5), np.full(4, 0.5), Options())  # fmt: skip
    from solver.raster import learned

    if learned.available():
        vectorize(img, VectorizeOptions(mode="auto", detector="learned"))


@dataclass
class Runtime:
    """Created in the app's lifespan; routes reach it through ``request.app.state.runtime``."""

    settings: Settings
    slots: SolveSlots = field(init=False)
    ready: threading.Event = field(default_factory=threading.Event)
    pool: WorkerPool | None = field(init=False, default=None)
    threads: ThreadPoolExecutor | None = field(init=False, default=None)
    _follow: asyncio.Task[None] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.slots = SolveSlots(self.settings.max_concurrency, self.settings.max_queue)
        CAPACITY.set(self.settings.max_concurrency + self.settings.max_queue)

    @property
    def processes(self) -> bool:
        """Whether solves run in worker processes."""
        return self.settings.executor == "process"

    async def start(self) -> None:
        """Start the workers (warming up in the background); :attr:`ready` follows them."""
        n = self.settings.max_concurrency
        if self.settings.warmup:
            # numba's cache (NUMBA_CACHE_DIR) loads in seconds; after a change to solver/ (a new
            # cache directory) each warm-up compiles every kernel first, which takes minutes
            log.info("warming up the solver: its kernels load from the cache in seconds, or compile in "
                     "about 2 min on the first start after a change to solver/; /readyz answers 503 until then",
                     extra={"numba_cache": os.environ.get("NUMBA_CACHE_DIR", "")})  # fmt: skip
        if self.processes:
            self.pool = WorkerPool(n, warm if self.settings.warmup else None,
                                   start_timeout=self.settings.worker_start_timeout)  # fmt: skip
            await self.pool.start()
            pool = self.pool

            async def follow() -> None:
                await pool.ready.wait()
                log.info("solve pool warmed up; ready", extra={"workers": len(pool.pids)})
                self.ready.set()

            self._follow = asyncio.ensure_future(follow())
            return
        self.threads = ThreadPoolExecutor(max_workers=n, thread_name_prefix="solve")
        if self.settings.warmup:
            threading.Thread(target=self._warm_here, name="warm-up", daemon=True).start()
        else:
            self.ready.set()

    def _warm_here(self) -> None:
        try:
            warm()
        except Exception:  # pragma: no cover - logged and left not ready
            log.exception("warm-up failed")
            return
        self.ready.set()
        log.info("solver warmed up; ready")

    async def run(
        self, fn: Callable[..., T], *args: Any, timeout: float | None = None, brief: bool = False
    ) -> T:
        """Run ``fn(*args)`` in a worker, holding an admission slot until the work ends.

        ``brief``: milliseconds of work, which another call may wait behind
        (:class:`service.pool.WorkerPool`).

        A worker that dies mid-call raises :class:`WorkerLost` (503); one still running at
        ``timeout`` is killed and replaced (``TimeoutError``). With threads, work that
        outlives its timeout runs on, holding its slot, until it ends.
        """
        if self.pool is not None:
            try:
                return await self.pool.run(fn, *args, timeout=timeout, brief=brief)
            except WorkerDied as exc:
                raise WorkerLost("the worker process running this request died; it is being restarted, retry",
                                 retry_after=self.settings.retry_after) from exc  # fmt: skip
            finally:
                self.slots.release()
        assert self.threads is not None, "Runtime.start() was not awaited"
        future = self.threads.submit(fn, *args)
        future.add_done_callback(lambda _: self.slots.release_threadsafe())
        return await asyncio.wait_for(asyncio.wrap_future(future), timeout=timeout)

    async def close(self) -> None:
        """Stop the workers (after the server has drained its requests)."""
        if self._follow is not None:
            self._follow.cancel()
        if self.pool is not None:
            await self.pool.close()
        if self.threads is not None:
            self.threads.shutdown(wait=True, cancel_futures=True)
