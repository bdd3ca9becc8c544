"""GET /: the playground page (static files in service/static, no build step, no dependencies)."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from starlette.responses import FileResponse

STATIC = Path(__file__).resolve().parents[1] / "static"

router = APIRouter(include_in_schema=False)


@router.get("/")
async def index() -> FileResponse:
    """The playground: draw, drag, see the curve, its curvature comb and diagnostics; vectorize sketches."""
    return FileResponse(STATIC / "index.html", media_type="text/html; charset=utf-8")
