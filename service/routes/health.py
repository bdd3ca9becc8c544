"""Liveness and readiness."""

from __future__ import annotations

from fastapi import APIRouter, Request
from starlette.responses import Response

from service.observability import exposition
from service.problems import NotReady
from service.runtime import Runtime
from service.schemas import PROBLEMS, Health

router = APIRouter(tags=["health"])


@router.get("/healthz", summary="Liveness: the process serves requests", response_model=Health)
async def healthz() -> Health:
    """Always ``ok`` while the event loop runs."""
    return Health(status="ok")


@router.get("/readyz", summary="Readiness: the solver is compiled and warmed up", response_model=Health,
            responses={503: PROBLEMS[503]})  # fmt: skip
async def readyz(request: Request) -> Health:
    """``ready`` once the start-up warm-up solve has finished, else 503 ``not-ready``."""
    runtime: Runtime = request.app.state.runtime
    if not runtime.ready.is_set():
        raise NotReady("the solver is still compiling its kernels", retry_after=runtime.settings.retry_after)
    return Health(status="ready")


@router.get(
    "/metrics",
    summary="Prometheus metrics of this process",
    response_class=Response,
    responses={200: {"content": {"text/plain": {"schema": {"type": "string"}}},
                     "description": "Prometheus text exposition (requests, latency, solves, vectorize stages, pool)."}},
)  # fmt: skip
async def metrics() -> Response:
    """Prometheus text exposition of this process's metrics.

    Requests by route and status, latency histograms, solve iterations and unconverged
    solves, vectorize stage times, solve-pool occupancy and rejections.
    """
    body, ctype = exposition()
    return Response(body, media_type=ctype)
