"""RFC 9457 problem details: one table from error class to (status, type, title), and handlers."""

from __future__ import annotations

import json
import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import JSONResponse

from solver.errors import DegenerateCurveError, InvalidOptionError, InvalidPointsError, NonFiniteResultError

log = logging.getLogger("kcurve")

PROBLEM_JSON = "application/problem+json"
PROBLEM_BASE = "https://kcurve.dev/problems/"


class ServiceError(Exception):
    """An error the service answers with a problem; ``fields`` become extension members."""

    status = 500
    kind = "internal"
    title = "Internal error"

    def __init__(self, detail: str, **fields: Any) -> None:
        super().__init__(detail)
        self.detail = detail
        self.fields = fields

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle with the extension fields (the work may run in a worker process)."""
        return (_rebuild, (type(self), self.detail, self.fields))


def _rebuild(cls: type[ServiceError], detail: str, fields: dict[str, Any]) -> ServiceError:
    return cls(detail, **fields)


class LimitExceeded(ServiceError):
    """A configured limit (points, bytes) was exceeded."""

    status = 413
    kind = "limit-exceeded"
    title = "Request exceeds a limit"


class UnsupportedMediaType(ServiceError):
    """The body is not of a media type the endpoint takes."""

    status = 415
    kind = "unsupported-media-type"
    title = "Unsupported media type"


class Saturated(ServiceError):
    """Every solve slot and queue place is taken."""

    status = 503
    kind = "saturated"
    title = "Service saturated"


class WorkerLost(ServiceError):
    """The worker process running the request died (killed, out of memory); the pool restarts."""

    status = 503
    kind = "worker-lost"
    title = "Worker lost"


class NotReady(ServiceError):
    """The service is still warming up."""

    status = 503
    kind = "not-ready"
    title = "Service not ready"


class SolveTimeout(ServiceError):
    """The solve did not finish within the request time limit."""

    status = 504
    kind = "timeout"
    title = "Solve timed out"


#: solver exception class -> (status, type suffix, title)
SOLVER_PROBLEMS: dict[type[Exception], tuple[int, str, str]] = {
    InvalidPointsError: (422, "invalid-points", "Invalid points"),
    InvalidOptionError: (422, "invalid-option", "Invalid option"),
    DegenerateCurveError: (422, "degenerate-input", "Input admits no curve of this family"),
    NonFiniteResultError: (422, "non-finite-result", "The solve broke down numerically"),
}

#: every problem type the service can answer with (listed in api/openapi.yaml)
PROBLEM_TYPES = sorted(
    {v[1] for v in SOLVER_PROBLEMS.values()}
    | {
        c.kind
        for c in (
            LimitExceeded,
            UnsupportedMediaType,
            Saturated,
            NotReady,
            SolveTimeout,
            ServiceError,
            WorkerLost,
        )
    }
    | {
        "malformed-json",
        "validation-error",
        "not-found",
        "method-not-allowed",
        "http-error",
        "invalid-image",
        "body-timeout",
    }
)


def pointer(loc: tuple[Any, ...]) -> str:
    """JSON pointer (RFC 6901) of a pydantic error location, without the leading ``body``."""
    parts = [str(p) for p in loc]
    if parts and parts[0] == "body":
        parts = parts[1:]
    return "/" + "/".join(p.replace("~", "~0").replace("/", "~1") for p in parts)


def problem(request: Request, status: int, kind: str, title: str, detail: str, **extra: Any) -> JSONResponse:
    """A problem+json response; ``instance`` names this request."""
    rid = getattr(request.state, "request_id", None) or "unknown"
    body: dict[str, Any] = {
        "type": PROBLEM_BASE + kind,
        "title": title,
        "status": status,
        "detail": detail,
        "instance": f"urn:kcurve:request:{rid}",
    }
    body.update(extra)
    headers = {}
    if "retry_after" in extra:
        headers["Retry-After"] = str(extra["retry_after"])
    return JSONResponse(body, status_code=status, media_type=PROBLEM_JSON, headers=headers)


async def on_service_error(request: Request, exc: Exception) -> JSONResponse:
    """Answer a :class:`ServiceError` with its own status and fields."""
    assert isinstance(exc, ServiceError)
    return problem(request, exc.status, exc.kind, exc.title, exc.detail, **exc.fields)


async def on_solver_error(request: Request, exc: Exception) -> JSONResponse:
    """Answer a solver error by the table, naming its field."""
    status, kind, title = next(v for k, v in SOLVER_PROBLEMS.items() if isinstance(exc, k))
    field = getattr(exc, "field", "points")
    extra: dict[str, Any] = {
        "errors": [
            {"pointer": "/" + field.replace("[", ".").replace("]", "").replace(".", "/"), "detail": str(exc)}
        ]
    }
    indices = getattr(exc, "indices", [])
    if indices:
        extra["indices"] = indices
    return problem(request, status, kind, title, str(exc), **extra)


async def on_validation_error(request: Request, exc: Exception) -> JSONResponse:
    """Answer malformed JSON 400 and field errors 422, each with its JSON pointer."""
    assert isinstance(exc, RequestValidationError)
    errors = exc.errors()
    if any(e.get("type") == "json_invalid" for e in errors):
        msg = next(e for e in errors if e.get("type") == "json_invalid")
        ctx = msg.get("ctx", {}) or {}
        detail = f"the body is not valid JSON: {ctx.get('error', 'malformed')}"
        return problem(request, 400, "malformed-json", "Malformed JSON", detail,
                       errors=[{"pointer": "/", "detail": detail}])  # fmt: skip
    out = []
    for e in errors:
        out.append({"pointer": pointer(tuple(e.get("loc", ()))), "detail": str(e.get("msg", "invalid"))})
    first = out[0] if out else {"pointer": "/", "detail": "invalid request"}
    detail = f"{first['pointer']}: {first['detail']}" + (
        f" (and {len(out) - 1} more)" if len(out) > 1 else ""
    )
    return problem(request, 422, "validation-error", "Request validation failed", detail, errors=out[:100])


async def on_http_error(request: Request, exc: Exception) -> JSONResponse:
    """Answer routing errors (404, 405 with Allow) as problems."""
    assert isinstance(exc, StarletteHTTPException)
    kinds = {404: ("not-found", "Not found"), 405: ("method-not-allowed", "Method not allowed")}
    kind, title = kinds.get(exc.status_code, ("http-error", "HTTP error"))
    resp = problem(request, exc.status_code, kind, title, str(exc.detail))
    for name, value in (exc.headers or {}).items():
        resp.headers[name] = value
    return resp


async def on_unexpected(request: Request, exc: Exception) -> JSONResponse:
    """Answer anything else 500, details only in the log."""
    rid = getattr(request.state, "request_id", "unknown")
    log.exception("unhandled error in request %s", rid)
    return problem(request, 500, "internal", "Internal error", f"an internal error occurred (request {rid})")


def install(app: FastAPI) -> None:
    """Register every handler on ``app``."""
    app.add_exception_handler(ServiceError, on_service_error)
    for cls in SOLVER_PROBLEMS:
        app.add_exception_handler(cls, on_solver_error)
    app.add_exception_handler(RequestValidationError, on_validation_error)
    app.add_exception_handler(StarletteHTTPException, on_http_error)
    app.add_exception_handler(Exception, on_unexpected)


def raw_problem(status: int, kind: str, title: str, detail: str, **extra: Any) -> bytes:
    """Problem body as bytes, for ASGI middleware that answers before routing."""
    body = {"type": PROBLEM_BASE + kind, "title": title, "status": status, "detail": detail}
    body.update(extra)
    return json.dumps(body).encode()
