"""POST /v1/vectorize: a raster sketch in, traced and fitted paths out."""

from __future__ import annotations

import time
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError
from starlette.datastructures import UploadFile

from service import imaging
from service.jsonio import EncodedJSON, dumps
from service.observability import REJECTED, observe_stages
from service.problems import LimitExceeded, Saturated, SolveTimeout, UnsupportedMediaType
from service.runtime import Runtime
from service.schemas import PROBLEMS, VectorizeQuery, VectorizeResponse
from solver.errors import InvalidOptionError
from solver.raster.pipeline import VectorizeOptions, vectorize

router = APIRouter(prefix="/v1", tags=["vectorize"])

IMAGE_TYPES = ["image/png", "image/jpeg", "image/webp", "image/bmp", "image/tiff"]
_BINARY = {"schema": {"type": "string", "format": "binary"}}
_OPTION_FIELDS = {name: {"type": "string", "description": f"Same as the `{name}` query parameter."}
                  for name in VectorizeQuery.model_fields}  # fmt: skip
REQUEST_BODY = {
    "required": True,
    "description": "The image: a multipart form with the file in `image` (option fields may ride along and "
    "override the query), or the raw image bytes with an `image/*` content type.",
    "content": {
        "multipart/form-data": {
            "schema": {
                "type": "object",
                "required": ["image"],
                "properties": {"image": {"type": "string", "format": "binary"}, **_OPTION_FIELDS},
            }
        },
        **{t: _BINARY for t in IMAGE_TYPES},
        "application/octet-stream": _BINARY,
    },
}


async def _image_and_fields(request: Request) -> tuple[bytes, dict[str, str]]:
    ctype = request.headers.get("content-type", "")
    main = ctype.split(";")[0].strip().lower()
    if main == "multipart/form-data":
        try:
            form = await request.form(max_files=1, max_fields=len(VectorizeQuery.model_fields) + 1)
        except Exception as exc:  # malformed multipart: python-multipart's own errors
            raise imaging.BadImage(f"the multipart body does not parse: {exc}", field="body") from exc
        fields: dict[str, str] = {}
        image = None
        for key, value in form.multi_items():
            if isinstance(value, UploadFile):
                if key != "image":
                    raise imaging.BadImage(
                        f'unexpected file part "{key}"; send the image as "image"', field=key
                    )
                image = await value.read()
            else:
                fields[key] = value
        if image is None:
            if "image" in fields:
                image = fields.pop("image").encode("latin-1")
            else:
                raise imaging.BadImage('the multipart form has no "image" part', field="image")
        return image, fields
    if main.startswith("image/") or main == "application/octet-stream":
        return await request.body(), {}
    raise UnsupportedMediaType(
        f'send the image as multipart/form-data (field "image") or as a raw image/* body, got {ctype or "no content type"}',
        field="content-type",
    )


@router.post(
    "/vectorize",
    summary="Trace a raster sketch and fit κ-curves through its salient points",
    response_model=VectorizeResponse,
    responses=PROBLEMS,
    openapi_extra={"requestBody": REQUEST_BODY},
)
async def vectorize_image(request: Request, query: Annotated[VectorizeQuery, Query()]) -> EncodedJSON:
    """Decode (limits checked on the header first), trace, detect salient points, fit, export."""
    runtime: Runtime = request.app.state.runtime
    settings = runtime.settings
    data, fields = await _image_and_fields(request)
    if fields:
        unknown = [k for k in fields if k not in VectorizeQuery.model_fields]
        if unknown:
            raise RequestValidationError(
                [{"type": "extra_forbidden", "loc": ("body", k), "msg": "unknown option", "input": fields[k]}
                 for k in unknown]
            )  # fmt: skip
        try:
            query = VectorizeQuery.model_validate({**query.model_dump(exclude_unset=True), **fields})
        except ValidationError as exc:
            raise RequestValidationError([{**e, "loc": ("body", *e["loc"])} for e in exc.errors()]) from None
    if query.detector == "learned":
        from solver.raster import learned

        if not learned.available():
            raise InvalidOptionError(
                'detector "learned" is not available in this build (its model is not shipped yet); use "classical"',
                field="detector",
            )
    if not runtime.slots.try_acquire():
        REJECTED.inc()
        raise Saturated("every solve slot is busy; retry shortly", retry_after=settings.retry_after)
    opts = VectorizeOptions(**query.model_dump(), max_paths=settings.max_paths, simplify_budget=settings.simplify_budget,
                            fit_budget=settings.fit_budget, thinning_budget=settings.thinning_budget)  # fmt: skip
    try:
        encoded, timings = await runtime.run(
            _run, data, settings.max_image_pixels, opts, timeout=settings.request_timeout
        )
    except TimeoutError as exc:
        raise SolveTimeout(f"vectorizing took longer than {settings.request_timeout} s",
                           limit=settings.request_timeout) from exc  # fmt: skip
    observe_stages(timings)
    return EncodedJSON(encoded)


def _run(data: bytes, max_pixels: int, opts: VectorizeOptions) -> tuple[bytes, dict[str, float]]:
    """In the worker: decode, vectorize, encode; the loop gets the bytes and the stage times."""
    result = vectorize_bytes(data, max_pixels, opts)
    return dumps(result), result["timings"]


def vectorize_bytes(data: bytes, max_pixels: int, opts: VectorizeOptions) -> dict[str, Any]:
    """Decode ``data`` (limits checked on its header) and vectorize it; timings include decoding."""
    t0 = time.perf_counter()
    gray, header = imaging.decode(data, max_pixels, imaging.ground_for(opts.ink))
    decode_ms = (time.perf_counter() - t0) * 1e3
    try:
        result = vectorize(gray, opts)
    except ValueError as exc:  # too many components
        raise LimitExceeded(str(exc), limit=opts.max_paths, field="image") from exc
    result["image"].update(format=header.format, mode=header.mode)
    result["timings"] = {"decode": round(decode_ms, 3), **result["timings"]}
    return result
