"""Process-wide resources: settings, the solve pool, admission slots, readiness.

Solves run in a pool of worker processes (``KCURVE_EXECUTOR=process``, the default; ``thread``
keeps them in this process): CPU-bound work does not hold the event loop's GIL, and a worker
that dies (killed, out of memory) costs only its own request, answered 503 ``worker-lost``,
while the pool is rebuilt for the next one. Each worker warms up when it starts (the numba
kernels from their cache, the vectorizer and the learned model); ``/readyz`` says ready once
every worker has.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, TypeVar

import solver
from service.limits import SolveSlots
from service.observability import CAPACITY
from service.problems import WorkerLost
from service.settings import Settings

log = logging.getLogger("kcurve")
T = TypeVar("T")


def warm() -> None:
    """Compile (or load from cache) the numba kernels, the vectorizer and the learned model."""
    import numpy as np

    from solver.raster.pipeline import VectorizeOptions, vectorize

    solver.fit([(-1, 0), (0, 1), (1, 0), (2, 1)])
    solver.fit([(0, 0), (1, 0), (1, 1), (0, 1)], closed=True)
    img = np.full((64, 128), 255, np.uint8)
    img[8:56, 8:56] = 0
    img[24:40, 24:40] = 255
    yy, xx = np.mgrid[0:64, 0:128]
    r = np.hypot(xx - 96, yy - 32)
    img[(r > 18) & (r < 22)] = 0
    vectorize(img, VectorizeOptions(mode="auto"))
    from solver.raster import learned

    if learned.available():
        vectorize(img, VectorizeOptions(mode="auto", detector="learned"))


def _worker_init() -> None:
    """Worker process start: leave signals to the server process, then warm up."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    warm()


def _ping(seconds: float) -> int:
    time.sleep(seconds)
    return multiprocessing.current_process().pid or 0


@dataclass
class Runtime:
    """Created in the app's lifespan; routes reach it through ``request.app.state.runtime``."""

    settings: Settings
    executor: Executor = field(init=False)
    slots: SolveSlots = field(init=False)
    ready: threading.Event = field(default_factory=threading.Event)
    restarts: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self.executor = self._new_executor()
        self.slots = SolveSlots(self.settings.max_concurrency, self.settings.max_queue)
        CAPACITY.set(self.settings.max_concurrency + self.settings.max_queue)

    @property
    def processes(self) -> bool:
        """Whether solves run in worker processes."""
        return self.settings.executor == "process"

    def _new_executor(self) -> Executor:
        n = self.settings.max_concurrency
        if self.processes:
            ctx = multiprocessing.get_context("spawn")  # no fork of a threaded server
            return ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_worker_init)
        return ThreadPoolExecutor(max_workers=n, thread_name_prefix="solve")

    def restart(self, broken: Executor) -> None:
        """Replace a broken pool (once, however many requests saw it break)."""
        with self._lock:
            if self.executor is not broken:
                return
            self.restarts += 1
            log.warning("solve pool broken (a worker died); restarting it", extra={"restarts": self.restarts})
            self.executor = self._new_executor()
        broken.shutdown(wait=False, cancel_futures=True)

    def submit(self, fn: Callable[..., T], *args: Any) -> tuple[Future[T], Executor]:
        """Submit to the current pool (rebuilt first if it is already broken)."""
        executor = self.executor
        try:
            return executor.submit(fn, *args), executor
        except BrokenProcessPool:
            self.restart(executor)
            executor = self.executor
            return executor.submit(fn, *args), executor

    async def run(self, fn: Callable[..., T], *args: Any, timeout: float | None = None) -> T:
        """Run ``fn(*args)`` in the pool, holding an admission slot's release to its end.

        A worker that dies mid-call raises :class:`WorkerLost` (503) and rebuilds the pool.
        """
        future, executor = self.submit(fn, *args)
        future.add_done_callback(lambda _: self.slots.release_threadsafe())
        try:
            return await asyncio.wait_for(asyncio.wrap_future(future), timeout=timeout)
        except BrokenProcessPool as exc:
            self.restart(executor)
            raise WorkerLost("the worker process running this request died; the pool was restarted, retry",
                             retry_after=self.settings.retry_after) from exc  # fmt: skip

    def warm_up(self) -> None:
        """Warm every worker (or this process, with threads), then say ready."""
        try:
            if self.processes:
                n = self.settings.max_concurrency
                pids = {f.result() for f in [self.executor.submit(_ping, 0.5) for _ in range(n)]}
                log.info("solve pool warmed up", extra={"workers": len(pids)})
            else:
                warm()
        except Exception:  # pragma: no cover - logged and left not ready
            log.exception("warm-up failed")
            return
        self.ready.set()
        log.info("solver warmed up; ready")

    def close(self) -> None:
        """Stop accepting work and wait for running solves."""
        self.executor.shutdown(wait=True, cancel_futures=True)
