"""POST /v1/curves: fit a curve through points."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends, Request

import solver
from service.jsonio import EncodedJSON, dumps
from service.observability import REJECTED, observe_solve
from service.pool import PIPELINE_POINTS
from service.problems import LimitExceeded, Saturated, SolveTimeout, UnsupportedMediaType
from service.runtime import Runtime
from service.schemas import PROBLEMS, CurveRequest, CurveResponse

router = APIRouter(prefix="/v1", tags=["curves"])


async def require_json(request: Request) -> None:
    """Dependency: answer 415 before the body is parsed unless it is JSON.

    Async on purpose: FastAPI runs a plain function on its thread pool, a thread hop per request.
    """
    ctype = request.headers.get("content-type", "")
    main = ctype.split(";")[0].strip().lower()
    if main != "application/json" and not (main.startswith("application/") and main.endswith("+json")):
        raise UnsupportedMediaType(f"the body must be application/json, got {ctype or 'no content type'}",
                                   field="content-type")  # fmt: skip


@router.post(
    "/curves",
    summary="Fit a κ-curve through points",
    response_model=CurveResponse,
    responses=PROBLEMS,
    dependencies=[Depends(require_json)],
)
async def fit_curve(body: CurveRequest, request: Request) -> EncodedJSON:
    """Fit the curve and return its segments, SVG, diagnostics and warm-start state."""
    runtime: Runtime = request.app.state.runtime
    limit = runtime.settings.max_points
    if len(body.points) > limit:
        raise LimitExceeded(f'"points" has {len(body.points)} items; the limit is {limit}',
                            limit=limit, actual=len(body.points), field="points")  # fmt: skip
    if not runtime.slots.try_acquire():
        REJECTED.inc()
        raise Saturated("every solve slot is busy; retry shortly", retry_after=runtime.settings.retry_after)
    kwargs = body.to_solver()
    try:
        encoded, summary = await runtime.run(_solve, kwargs, timeout=runtime.settings.request_timeout,
                                             brief=len(body.points) <= PIPELINE_POINTS)  # fmt: skip
    except TimeoutError as exc:
        raise SolveTimeout(
            f"the solve took longer than {runtime.settings.request_timeout} s",
            limit=runtime.settings.request_timeout,
        ) from exc
    observe_solve(body.family, summary)
    return EncodedJSON(encoded)


def _solve(kwargs: dict[str, Any]) -> tuple[bytes, dict[str, Any]]:
    """In the worker: fit, encode; the loop gets the bytes and what the metrics need."""
    output = kwargs.pop("output", "native")
    result = solver.fit(**kwargs).to_json(output)
    d = result["diagnostics"]
    return dumps(result), {"iterations": d["iterations"], "converged": d["converged"], "status": d["status"]}
