"""The served OpenAPI document: FastAPI's, plus the limits and problem types of this service.

``api/openapi.yaml`` is this document for the default settings; ``tests/test_contract.py``
proves the two are equal, and ``scripts/export_openapi.py`` rewrites the file.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from service.problems import PROBLEM_BASE, PROBLEM_TYPES
from service.settings import Settings


def build_openapi(app: FastAPI, settings: Settings) -> dict[str, Any]:
    """Generate (once) and return the OpenAPI 3.1 document of ``app``."""
    if app.openapi_schema:
        return app.openapi_schema
    doc = get_openapi(
        title=app.title,
        version=app.version,
        openapi_version="3.1.0",
        summary=app.summary,
        description=app.description,
        routes=app.routes,
    )
    schemas = doc["components"]["schemas"]
    points = schemas["CurveRequest"]["properties"]["points"]
    points["minItems"] = 2
    points["maxItems"] = settings.max_points
    points["description"] += (
        f" At least 2 (open) or 3 (closed), at most {settings.max_points} (`KCURVE_MAX_POINTS`);"
        " more is answered 413. Coordinates are finite and within ±1e12."
    )
    # per-point option arrays hold one value per input point, so the point limit bounds them
    for prop in schemas["CurveOptions"]["properties"].values():
        for variant in prop.get("anyOf", [prop]):
            if variant.get("type") == "array":
                variant["maxItems"] = settings.max_points
    for name in ("HTTPValidationError", "ValidationError"):
        schemas.pop(name, None)
    for path in doc["paths"].values():
        for op in path.values():
            for resp in op.get("responses", {}).values():
                content = resp.get("content", {})
                if "application/problem+json" in content and "application/json" in content:
                    content["application/problem+json"] = content.pop("application/json")
    doc["components"]["x-kcurve-limits"] = {
        "max_points": settings.max_points,
        "max_body_bytes": settings.max_body_bytes,
        "max_image_pixels": settings.max_image_pixels,
        "max_paths": settings.max_paths,
        "max_batch_items": settings.max_batch_items,
        "max_concurrency": settings.max_concurrency
        if "max_concurrency" in settings.model_fields_set
        else "usable CPUs / workers",
        "max_queue": settings.max_queue,
        "request_timeout_seconds": settings.request_timeout,
        "simplify_budget_seconds": settings.simplify_budget,
        "fit_budget_seconds": settings.fit_budget,
        "thinning_budget_pixel_passes": settings.thinning_budget,
        "body_timeout_seconds": settings.body_timeout,
        "max_abs_coordinate": 1e12,
        "max_iterations": 20_000,
        "max_samples_per_segment": 256,
    }
    doc["components"]["x-problem-types"] = [PROBLEM_BASE + kind for kind in PROBLEM_TYPES]
    app.openapi_schema = doc
    return doc

