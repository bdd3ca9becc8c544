"""Process-wide resources: settings, the solve thread pool, admission slots, readiness."""

from __future__ import annotations

import logging
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import solver
from service.limits import SolveSlots
from service.observability import CAPACITY
from service.settings import Settings

log = logging.getLogger("kcurve")


@dataclass
class Runtime:
    """Created in the app's lifespan; routes reach it through ``request.app.state.runtime``."""

    settings: Settings
    executor: ThreadPoolExecutor = field(init=False)
    slots: SolveSlots = field(init=False)
    ready: threading.Event = field(default_factory=threading.Event)

    def __post_init__(self) -> None:
        self.executor = ThreadPoolExecutor(
            max_workers=self.settings.max_concurrency, thread_name_prefix="solve"
        )
        self.slots = SolveSlots(self.settings.max_concurrency, self.settings.max_queue)
        CAPACITY.set(self.settings.max_concurrency + self.settings.max_queue)

    def warm_up(self) -> None:
        """Compile the numba kernels (or load them from cache) with one small solve of each kind."""
        try:
            solver.fit([(-1, 0), (0, 1), (1, 0), (2, 1)])
            solver.fit([(0, 0), (1, 0), (1, 1), (0, 1)], closed=True)
            self._warm_vectorize()
        except Exception:  # pragma: no cover - logged and left not ready
            log.exception("warm-up solve failed")
            return
        self.ready.set()
        log.info("solver warmed up; ready")

    @staticmethod
    def _warm_vectorize() -> None:
        """One small vectorize (a filled square with a hole, a ring stroke): loads every kernel it uses."""
        import numpy as np

        from solver.raster.pipeline import VectorizeOptions, vectorize

        img = np.full((64, 128), 255, np.uint8)
        img[8:56, 8:56] = 0
        img[24:40, 24:40] = 255
        yy, xx = np.mgrid[0:64, 0:128]
        r = np.hypot(xx - 96, yy - 32)
        img[(r > 18) & (r < 22)] = 0
        vectorize(img, VectorizeOptions(mode="auto"))
        from solver.raster import learned

        if learned.available():  # the model loads before /readyz says ready
            vectorize(img, VectorizeOptions(mode="auto", detector="learned"))

    def close(self) -> None:
        """Stop accepting work and wait for running solves."""
        self.executor.shutdown(wait=True, cancel_futures=True)
