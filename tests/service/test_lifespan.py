"""The app's start-up, run in process (its lifespan context, driven directly)."""

from __future__ import annotations

import asyncio
import gc

from service.app import create_app
from service.settings import Settings


def test_start_up_freezes_the_heap_it_built():
    """A full collection must not walk what start-up imported and built (~120,000 objects:
    ~30-50 ms per collection, a stall of every request in flight)."""
    app = create_app(Settings(warmup=False, executor="thread"))

    async def start_and_count() -> int:
        async with app.router.lifespan_context(app):
            return gc.get_freeze_count()

    gc.unfreeze()
    assert gc.get_freeze_count() == 0
    try:
        assert asyncio.run(start_and_count()) > 50_000
    finally:
        gc.unfreeze()
