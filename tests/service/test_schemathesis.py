"""Property-based contract testing of the live server with schemathesis (bounded examples)."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.live

#: Examples per operation: 250 x 6 operations = well over 1,000 generated cases per run.
MAX_EXAMPLES = 250


def test_schemathesis_finds_no_server_error_and_no_contract_violation(server, tmp_path):
    # positive_data_acceptance is excluded on purpose: schema-valid points can still be
    # geometrically degenerate (all equal, collinear with a reversal) and get a documented 422.
    cmd = [
        sys.executable, "-m", "schemathesis.cli", "run", str(ROOT / "api" / "openapi.yaml"),
        "--url", server, "-n", str(MAX_EXAMPLES), "--seed", "20261213",
        "--checks", "all", "--exclude-checks", "positive_data_acceptance",
        "--generation-database", "none", "--request-timeout", "60",
        # one worker: hypothesis describes filter lambdas with ast.parse, which CPython 3.11
        # can fail from two threads at once ("AST constructor recursion depth mismatch",
        # python/cpython#106905); it did once in a clean-clone CI run
        "--workers", "1",
    ]  # fmt: skip
    env = {**os.environ, "SCHEMATHESIS_HOOKS": "tests.service.schemathesis_hooks",
           "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]
    found = re.search(r"(\d+) generated", proc.stdout)
    assert found and int(found.group(1)) >= 1000, proc.stdout[-3000:]
