"""create_app(settings): routers, problem handlers, middleware, the lifespan; ``app`` for uvicorn."""

from __future__ import annotations

import gc
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from functools import partial
from typing import Any

from fastapi import FastAPI
from starlette.middleware.cors import CORSMiddleware
from starlette.staticfiles import StaticFiles

from service import problems
from service.limits import RequestContext
from service.openapi import build_openapi
from service.routes import batch, curves, health, playground, vectorize
from service.runtime import Runtime
from service.settings import Settings, get_settings

DESCRIPTION = """\
kcurve fits κ-curves: piecewise quadratic Béziers through the input points whose local
maxima of curvature magnitude lie exactly at those points, G2 except at inflections.
Every response carries diagnostics measured on the returned curve. Errors are RFC 9457
problem details (`application/problem+json`) naming the field at fault.
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the ASGI application for ``settings`` (default: from the environment)."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        runtime = Runtime(settings)
        app.state.runtime = runtime
        await runtime.start()
        # what start-up imported and built lives as long as the process: out of the
        # collector's reach with it, or every full collection walks ~120,000 objects (~30–50 ms
        # here, a stall of every request in flight; bench/load.py-style runs, 1 worker, 32
        # connections: p99 46–57 ms before, 39–42 after). The solve workers do the same.
        gc.collect()
        gc.freeze()
        yield
        await runtime.close()

    app = FastAPI(
        title="kcurve",
        version="0.1.0",
        summary="Curve fitting with curvature maxima exactly at the input points.",
        description=DESCRIPTION,
        lifespan=lifespan,
    )
    app.include_router(curves.router)
    app.include_router(playground.router)
    app.mount("/static", StaticFiles(directory=playground.STATIC), name="static")
    app.include_router(vectorize.router)
    app.include_router(batch.router)
    app.include_router(health.router)
    problems.install(app)
    origins = [o.strip() for o in settings.cors_origins.split(",") if o.strip()]
    if origins:
        app.add_middleware(CORSMiddleware, allow_origins=origins, allow_methods=["GET", "POST"],
                           allow_headers=["content-type", "x-request-id"], expose_headers=["x-request-id"],
                           max_age=600)  # fmt: skip
    app.add_middleware(
        RequestContext, max_body_bytes=settings.max_body_bytes, body_timeout=settings.body_timeout
    )
    openapi: Any = partial(build_openapi, app, settings)
    app.openapi = openapi  # type: ignore[method-assign]
    return app


app = create_app()
