"""Shared fixtures: the reference shapes of ../shared/reference-shapes/."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.service.live import start_server, stop_server

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("KCURVE_SHARED", ROOT.parent / "shared"))
REFERENCE = SHARED / "reference-shapes"


def reference_curves() -> list[tuple[str, dict[str, Any]]]:
    """Every curve of every reference file, as (id, {closed, points, ...})."""
    out = []
    for path in sorted(REFERENCE.glob("*.json")):
        data = json.loads(path.read_text())
        for i, curve in enumerate(data["curves"]):
            out.append((f"{path.stem}[{i}]", curve))
    return out


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not REFERENCE.is_dir():
        pytest.fail(f"reference shapes not found at {REFERENCE} (set KCURVE_SHARED)")
    return SHARED


@pytest.fixture(scope="session")
def server_process() -> Iterator[tuple[object, str]]:
    proc, url = start_server({"KCURVE_MAX_POINTS": "10000", "KCURVE_MAX_BODY_BYTES": str(8 * 1024 * 1024)})
    yield proc, url
    stop_server(proc)


@pytest.fixture(scope="session")
def server(server_process) -> str:
    return server_process[1]


@pytest.fixture(scope="session")
def client(server: str) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server, timeout=60) as c:
        yield c
