"""Prometheus metrics and JSON logs (one line per request, with its request id).

Metrics live in this process's registry (``prometheus_client``): with several uvicorn
workers each process exports its own, and a scrape sees the one that answers (run one worker
per pod and scale with replicas, as ``deploy/`` does).
"""

from __future__ import annotations

import logging
import time
from typing import Any

import orjson
from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
)

REGISTRY = CollectorRegistry(auto_describe=True)

#: Routes reported by name; anything else is "other" (bounded label values).
ROUTES = ("/v1/curves", "/v1/vectorize", "/v1/batch", "/healthz", "/readyz", "/metrics", "/")

REQUESTS = Counter("kcurve_requests", "HTTP requests by route, method and status.",
                   ["route", "method", "status"], registry=REGISTRY)  # fmt: skip
LATENCY = Histogram(
    "kcurve_request_seconds", "Request latency by route (first byte of the body read to last byte sent).",
    ["route"], registry=REGISTRY,
    buckets=(0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30),
)  # fmt: skip
SOLVE_ITERATIONS = Histogram(
    "kcurve_solve_iterations", "Iterations of the solves behind /v1/curves, by family.", ["family"],
    registry=REGISTRY, buckets=(1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 20000),
)  # fmt: skip
SOLVE_FAILURES = Counter("kcurve_solve_unconverged", "Solves answered without converging, by family and status.",
                         ["family", "status"], registry=REGISTRY)  # fmt: skip
STAGE = Histogram(
    "kcurve_vectorize_stage_seconds", "Time per /v1/vectorize stage.", ["stage"], registry=REGISTRY,
    buckets=(0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10),
)  # fmt: skip
IN_FLIGHT = Gauge("kcurve_pool_in_flight", "Solves running or queued in the solve pool.", registry=REGISTRY)
CAPACITY = Gauge("kcurve_pool_capacity", "Solve slots plus queue places (beyond: 503).", registry=REGISTRY)
REJECTED = Counter(
    "kcurve_pool_rejected", "Requests answered 503 because the pool was full.", registry=REGISTRY
)
WORKER_RESTARTS = Counter(
    "kcurve_pool_worker_restarts", "Solve worker processes replaced (died, or killed at a request's timeout).",
    registry=REGISTRY,
)  # fmt: skip


def route_of(path: str) -> str:
    """The label for ``path``: a known route, ``/static`` or ``other``."""
    if path in ROUTES:
        return path
    return "/static" if path.startswith("/static/") else "other"


def observe_request(path: str, method: str, status: int, seconds: float) -> None:
    """Count one request and its latency."""
    route = route_of(path)
    REQUESTS.labels(route, method, str(status)).inc()
    LATENCY.labels(route).observe(seconds)


def observe_solve(family: str, diagnostics: dict[str, Any]) -> None:
    """Iterations and (non-)convergence of one solve."""
    SOLVE_ITERATIONS.labels(family).observe(float(diagnostics.get("iterations", 0)))
    if not diagnostics.get("converged", False):
        SOLVE_FAILURES.labels(family, str(diagnostics.get("status", "unknown"))).inc()


def observe_stages(timings_ms: dict[str, float]) -> None:
    """Per-stage times of one vectorize."""
    for stage, ms in timings_ms.items():
        STAGE.labels(stage).observe(ms / 1000.0)


def exposition() -> tuple[bytes, str]:
    """The text exposition of every metric and its content type."""
    return generate_latest(REGISTRY), CONTENT_TYPE_LATEST


class JsonFormatter(logging.Formatter):
    """One JSON object per line: time, level, logger, message, and any ``extra`` fields."""

    SKIP = frozenset(logging.LogRecord("", 0, "", 0, "", (), None).__dict__) | {"message", "asctime"}

    def format(self, record: logging.LogRecord) -> str:
        """Render ``record`` as JSON."""
        out: dict[str, Any] = {
            "time": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created))
            + f".{int(record.msecs):03d}Z",
            "level": record.levelname.lower(),
            "logger": record.name,
            "message": record.getMessage(),
        }
        for key, value in record.__dict__.items():
            if key not in self.SKIP and not key.startswith("_"):
                out[key] = value
        if record.exc_info:
            out["exception"] = self.formatException(record.exc_info)
        return orjson.dumps(out, default=str).decode()


def log_config(level: str) -> dict[str, Any]:
    """``logging.config.dictConfig`` for uvicorn and kcurve: JSON lines on stderr."""
    handler = {"class": "logging.StreamHandler", "formatter": "json", "stream": "ext://sys.stderr"}
    return {
        "version": 1,
        "disable_existing_loggers": False,
        "formatters": {"json": {"()": JsonFormatter}},
        "handlers": {"default": handler},
        "loggers": {
            "uvicorn": {"handlers": ["default"], "level": level.upper(), "propagate": False},
            "uvicorn.error": {"handlers": ["default"], "level": level.upper(), "propagate": False},
            "uvicorn.access": {"handlers": [], "level": "WARNING", "propagate": False},
            "kcurve": {"handlers": ["default"], "level": level.upper(), "propagate": False},
        },
    }
