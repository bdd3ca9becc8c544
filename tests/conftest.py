"""Shared fixtures: the reference shapes of ../shared/reference-shapes/."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest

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
