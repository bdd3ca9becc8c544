from pathlib import Path

import pytest
import yaml

from service.app import create_app
from service.problems import PROBLEM_BASE, PROBLEM_TYPES
from service.settings import Settings

ROOT = Path(__file__).resolve().parents[1]
CONTRACT = yaml.safe_load((ROOT / "api" / "openapi.yaml").read_text())


def test_generated_schema_equals_the_contract_file():
    served = create_app(Settings(warmup=False)).openapi()
    assert served == CONTRACT, "api/openapi.yaml is stale: run `make openapi` and review the diff"


@pytest.mark.live
def test_served_schema_equals_the_contract_file(client):
    assert client.get("/openapi.json").json() == CONTRACT


def test_contract_limits_agree_with_the_defaults():
    s = Settings(warmup=False)
    points = CONTRACT["components"]["schemas"]["CurveRequest"]["properties"]["points"]
    assert points["maxItems"] == s.max_points == 10_000
    limits = CONTRACT["components"]["x-kcurve-limits"]
    assert limits["max_body_bytes"] == s.max_body_bytes
    assert limits["request_timeout_seconds"] == s.request_timeout


def test_every_problem_type_is_listed_in_the_contract():
    assert CONTRACT["components"]["x-problem-types"] == [PROBLEM_BASE + k for k in PROBLEM_TYPES]


def test_every_error_response_is_problem_json():
    for path, ops in CONTRACT["paths"].items():
        for method, op in ops.items():
            for code, resp in op["responses"].items():
                if int(code) >= 400:
                    assert list(resp["content"]) == ["application/problem+json"], (path, method, code)
