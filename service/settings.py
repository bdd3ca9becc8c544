"""Service configuration from ``KCURVE_*`` environment variables (pydantic-settings)."""

from __future__ import annotations

from functools import lru_cache
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from solver.cpus import usable_cpus


class Settings(BaseSettings):
    """Every knob of the service, with its unit; the defaults are the documented limits."""

    model_config = SettingsConfigDict(env_prefix="KCURVE_", extra="ignore")

    host: str = Field("0.0.0.0", description="Listen address.")
    port: int = Field(8080, ge=1, le=65535, description="Listen port.")
    workers: int = Field(1, ge=1, le=64, description="uvicorn worker processes.")
    log_level: str = Field("info", description="uvicorn log level.")
    max_points: int = Field(10_000, ge=3, le=1_000_000, description="Most points in one request.")
    max_body_bytes: int = Field(8 * 1024 * 1024, ge=1024, description="Largest request body, bytes.")
    max_concurrency: int = Field(
        default_factory=lambda data: max(1, usable_cpus() // data.get("workers", 1)), ge=1, le=256,
        description="Solves running at once in each server process (worker processes, or threads); by default "
        "the usable CPUs (the process's CPU affinity, capped by a cgroup CPU quota: a container's CPU limit) "
        "divided among the server processes (`workers`), at least 1: one solve per usable CPU in all.",
    )  # fmt: skip
    max_image_pixels: int = Field(16_000_000, ge=1, le=1_000_000_000,
                                  description="Most pixels (width x height, from the header) in one image.")  # fmt: skip
    max_batch_items: int = Field(
        1_000, ge=1, le=1_000_000, description="Most items (lines) in one /v1/batch body."
    )
    max_paths: int = Field(
        2_000, ge=1, le=1_000_000,
        description="Most ink components, and most traced paths (outlines, holes, centrelines), in one image.",
    )
    executor: Literal["process", "thread"] = Field(
        "process", description="Where solves run: a pool of worker processes, or threads of this one."
    )
    max_queue: int = Field(16, ge=0, le=10_000, description="Solves that may wait for a slot.")
    body_timeout: float = Field(
        10.0, gt=0, description="Seconds a request body may take to arrive before 408."
    )
    request_timeout: float = Field(20.0, gt=0, description="Seconds a solve may take before 504.")
    worker_start_timeout: float = Field(
        600.0, gt=0,
        description="Seconds a solve worker process may take to start and warm up (compile the kernels, load "
        "the model) before it counts as failed and is started again.",
    )  # fmt: skip
    simplify_budget: float = Field(
        10.0, gt=0,
        description="Seconds into a vectorize request (or batch item) after which `simplify` starts no more "
        "removals or polishes: the paths not simplified by then are returned as fitted (within tolerance) "
        "and `simplify_stopped` is true. Keep it below the request timeout.",
    )  # fmt: skip
    fit_budget: float = Field(
        15.0, gt=0,
        description="Seconds into a vectorize request (or batch item) after which the fit inserts no more "
        "points: the paths not refined by then are returned fitted through the points they have (their "
        "`within_tolerance` says whether the tolerance holds) and `fit_stopped` is true, instead of the "
        "request running into its timeout. Keep it below the request timeout.",
    )  # fmt: skip
    thinning_budget: float = Field(
        1.5e9, gt=0,
        description="`mode=auto`: pixel passes (a component's inscribed radius × its bounding box's pixels, "
        "~2.5 ns each here) past which a component that a reduced copy classifies as an outline, within 25% "
        "of the stroke rule's bounds, is not thinned in full to decide it; its paths' notes say so.",
    )  # fmt: skip
    retry_after: int = Field(1, ge=0, description="Retry-After seconds sent with 503.")
    cors_origins: str = Field(
        "", description="Comma-separated origins a browser may call the API from (CORS); empty: none."
    )
    warmup: bool = Field(True, description="Compile and run one solve before /readyz says ready.")


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings, read once from the environment."""
    return Settings()
