"""Write api/openapi.yaml from the application's served schema (default settings)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ["KCURVE_WARMUP"] = "false"

from service.app import create_app  # noqa: E402
from service.settings import Settings  # noqa: E402


def main() -> None:
    """Dump the schema as YAML, keys in the application's order."""
    doc = create_app(Settings(warmup=False)).openapi()
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=100)
    header = "# The kcurve API contract (OpenAPI 3.1). Generated from the app by scripts/export_openapi.py;\n# tests/test_contract.py proves the served schema equals this file.\n"
    (ROOT / "api" / "openapi.yaml").write_text(header + text)


if __name__ == "__main__":
    main()
