"""POST /v1/batch: many curve or vectorize items in one NDJSON stream, answered as they finish.

Each input line is one item: ``{"id": ..., "curves": {CurveRequest}}`` or
``{"id": ..., "vectorize": {"image": base64, "options": {VectorizeQuery}}}``. Each output line
carries the item's ``id`` and either ``result`` (the endpoint's answer) or ``problem`` (an RFC
9457 object with the status the endpoint would have answered), in the order items finish.
A malformed line is answered by a problem line naming it, never by failing the batch. Items
run on the solve pool, at most ``KCURVE_MAX_CONCURRENCY`` of one batch at once.
"""

from __future__ import annotations

import asyncio
import base64
import binascii
import json
from collections.abc import AsyncIterator, Callable
from functools import partial
from typing import Any

from fastapi import APIRouter, Request
from pydantic import ValidationError
from starlette.responses import StreamingResponse

import solver
from service import imaging
from service.jsonio import dumps
from service.observability import observe_solve, observe_stages
from service.pool import PIPELINE_POINTS
from service.problems import (
    PROBLEM_BASE,
    SOLVER_PROBLEMS,
    LimitExceeded,
    ServiceError,
    UnsupportedMediaType,
    pointer,
)
from service.routes.vectorize import vectorize_bytes
from service.runtime import Runtime
from service.schemas import PROBLEMS, CurveRequest, VectorizeQuery
from solver.raster.pipeline import VectorizeOptions

router = APIRouter(prefix="/v1", tags=["batch"])

NDJSON = "application/x-ndjson"
REQUEST_BODY = {
    "required": True,
    "description": 'One JSON object per line: `{"id": ..., "curves": {...}}` (a `/v1/curves` body) or '
    '`{"id": ..., "vectorize": {"image": "<base64>", "options": {...}}}` (`/v1/vectorize` options). '
    "At most `KCURVE_MAX_BATCH_ITEMS` lines.",
    # any bytes are a batch: every line, well-formed or not, is answered by a line of its own
    "content": {NDJSON: {"schema": {}}},
}


def problem_of(status: int, kind: str, title: str, detail: str, **extra: Any) -> dict[str, Any]:
    """A problem object (as the endpoints answer it) for one batch item."""
    return {"type": PROBLEM_BASE + kind, "title": title, "status": status, "detail": detail, **extra}


def _validation_problem(exc: ValidationError, prefix: str) -> dict[str, Any]:
    errors = [{"pointer": prefix + pointer(tuple(e.get("loc", ()))), "detail": str(e.get("msg", "invalid"))}
              for e in exc.errors()]  # fmt: skip
    first = errors[0] if errors else {"pointer": prefix, "detail": "invalid"}
    return problem_of(422, "validation-error", "Request validation failed",
                      f"{first['pointer']}: {first['detail']}", errors=errors[:100])  # fmt: skip


def _error_problem(exc: Exception) -> dict[str, Any]:
    if isinstance(exc, ServiceError):
        return problem_of(exc.status, exc.kind, exc.title, exc.detail, **exc.fields)
    for cls, (status, kind, title) in SOLVER_PROBLEMS.items():
        if isinstance(exc, cls):
            return problem_of(status, kind, title, str(exc), field=getattr(exc, "field", "points"))
    return problem_of(500, "internal", "Internal error", "the item failed unexpectedly")


def _run_curves(body: CurveRequest) -> dict[str, Any]:
    kwargs = body.to_solver()
    output = kwargs.pop("output", "native")
    return solver.fit(**kwargs).to_json(output)


def _run_vectorize(
    data: bytes, query: VectorizeQuery, max_pixels: int, max_paths: int, budget: float, fit_budget: float,
    thinning_budget: float,
) -> dict[str, Any]:  # fmt: skip
    opts = VectorizeOptions(**query.model_dump(), max_paths=max_paths, simplify_budget=budget, fit_budget=fit_budget,
                            thinning_budget=thinning_budget)  # fmt: skip
    return vectorize_bytes(data, max_pixels, opts)


@router.post(
    "/batch",
    summary="Many curve or vectorize items as NDJSON, streamed back as they finish",
    responses={200: {"content": {NDJSON: {"schema": {"type": "string"}}},
                     "description": "One JSON object per line: `{\"id\", \"result\"}` or `{\"id\", \"problem\"}`."},
               **{k: v for k, v in PROBLEMS.items() if k in (400, 413, 415)}},
    openapi_extra={"requestBody": REQUEST_BODY},
    response_class=StreamingResponse,
)  # fmt: skip
async def batch(request: Request) -> StreamingResponse:
    """Validate the line count, then run every item and stream one result line per item."""
    runtime: Runtime = request.app.state.runtime
    settings = runtime.settings
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if ctype not in (NDJSON, "application/jsonl", "application/json-seq"):
        raise UnsupportedMediaType(
            f"the body must be {NDJSON}, got {ctype or 'no content type'}", field="content-type"
        )
    lines = [ln for ln in (await request.body()).decode("utf-8", errors="replace").splitlines() if ln.strip()]
    if len(lines) > settings.max_batch_items:
        raise LimitExceeded(f"the batch has {len(lines)} items; the limit is {settings.max_batch_items}",
                            limit=settings.max_batch_items, actual=len(lines), field="body")  # fmt: skip
    gate = asyncio.Semaphore(settings.max_concurrency)

    async def one(index: int, line: str) -> dict[str, Any]:
        item_id: Any = None
        try:
            item = json.loads(line)
            if not isinstance(item, dict):
                raise ValueError("an item must be a JSON object")
            item_id = item.get("id", index)
            kinds = [k for k in ("curves", "vectorize") if k in item]
            extra = set(item) - {"id", "curves", "vectorize"}
            if len(kinds) != 1 or extra:
                return {"id": item_id, "line": index, "problem": problem_of(
                    422, "validation-error", "Request validation failed",
                    'an item has an "id" and exactly one of "curves" or "vectorize"'
                    + (f"; unknown members {sorted(extra)}" if extra else ""))}  # fmt: skip
            if kinds[0] == "curves":
                try:
                    body = CurveRequest.model_validate(item["curves"])
                except ValidationError as exc:
                    return {"id": item_id, "line": index, "problem": _validation_problem(exc, "/curves")}
                if len(body.points) > settings.max_points:
                    raise LimitExceeded(f'"points" has {len(body.points)} items; the limit is {settings.max_points}',
                                        limit=settings.max_points, actual=len(body.points), field="points")  # fmt: skip
                job: Callable[[], dict[str, Any]] = partial(_run_curves, body)
                brief = len(body.points) <= PIPELINE_POINTS
            else:
                spec = item["vectorize"]
                if not isinstance(spec, dict) or not isinstance(spec.get("image"), str):
                    raise imaging.BadImage(
                        '"vectorize.image" must be the image as a base64 string', field="image"
                    )
                try:
                    data = base64.b64decode(spec["image"], validate=True)
                except (binascii.Error, ValueError) as exc:
                    raise imaging.BadImage('"vectorize.image" is not valid base64', field="image") from exc
                try:
                    query = VectorizeQuery.model_validate(spec.get("options", {}))
                except ValidationError as exc:
                    return {
                        "id": item_id,
                        "line": index,
                        "problem": _validation_problem(exc, "/vectorize/options"),
                    }
                job = partial(_run_vectorize, data, query, settings.max_image_pixels, settings.max_paths,
                              settings.simplify_budget, settings.fit_budget, settings.thinning_budget)  # fmt: skip
                brief = False
            async with gate:
                while not runtime.slots.try_acquire():  # share the pool fairly with interactive requests
                    await asyncio.sleep(0.005)
                result = await runtime.run(job, timeout=settings.request_timeout, brief=brief)
            if "curves" in item:
                observe_solve(str(item["curves"].get("family", "kappa")), result["diagnostics"])
            else:
                observe_stages(result["timings"])
            return {"id": item_id, "line": index, "result": result}
        except json.JSONDecodeError as exc:
            return {"id": None, "line": index, "problem": problem_of(
                400, "malformed-json", "Malformed JSON", f"line {index} is not valid JSON: {exc.msg}")}  # fmt: skip
        except TimeoutError:
            return {"id": item_id, "line": index, "problem": problem_of(
                504, "timeout", "Solve timed out", f"the item took longer than {settings.request_timeout} s")}  # fmt: skip
        except ValueError as exc:
            return {"id": item_id, "line": index, "problem": problem_of(
                422, "validation-error", "Request validation failed", str(exc))}  # fmt: skip
        except Exception as exc:  # noqa: BLE001 - every failure becomes that item's problem line
            return {"id": item_id, "line": index, "problem": _error_problem(exc)}

    async def stream() -> AsyncIterator[bytes]:
        tasks = [asyncio.ensure_future(one(i, ln)) for i, ln in enumerate(lines)]
        try:
            for done in asyncio.as_completed(tasks):
                yield dumps(await done) + b"\n"
        finally:
            for t in tasks:
                t.cancel()

    return StreamingResponse(stream(), media_type=NDJSON)
