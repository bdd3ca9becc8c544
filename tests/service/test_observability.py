"""GET /metrics and the JSON request log of a live server."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.live


def metric(text: str, name: str, **labels: str) -> float:
    """The value of one sample of the exposition (0 if absent)."""
    want = ",".join(f'{k}="{v}"' for k, v in sorted(labels.items()))
    for line in text.splitlines():
        if line.startswith("#"):
            continue
        m = re.match(r"^([a-z_]+)(?:\{(.*)\})? (\S+)$", line)
        if not m or m.group(1) != name:
            continue
        got = ",".join(sorted((m.group(2) or "").split(","))) if m.group(2) else ""
        if got == want:
            return float(m.group(3))
    return 0.0


def test_metrics_count_requests_statuses_solves_and_the_pool(client):
    before = client.get("/metrics").text
    ok = metric(before, "kcurve_requests_total", route="/v1/curves", method="POST", status="200")
    bad = metric(before, "kcurve_requests_total", route="/v1/curves", method="POST", status="422")
    solves = metric(before, "kcurve_solve_iterations_count", family="kappa")
    assert client.post("/v1/curves", json={"points": [[0, 0], [1, 1], [2, 0]]}).status_code == 200
    assert client.post("/v1/curves", json={"points": [[0, 0]]}).status_code == 422
    after = client.get("/metrics")
    assert after.status_code == 200 and after.headers["content-type"].startswith("text/plain")
    text = after.text
    assert metric(text, "kcurve_requests_total", route="/v1/curves", method="POST", status="200") == ok + 1
    assert metric(text, "kcurve_requests_total", route="/v1/curves", method="POST", status="422") == bad + 1
    assert metric(text, "kcurve_solve_iterations_count", family="kappa") == solves + 1
    assert metric(text, "kcurve_request_seconds_count", route="/v1/curves") >= 2
    assert metric(text, "kcurve_pool_capacity") > 0
    assert "kcurve_vectorize_stage_seconds" in text and "kcurve_pool_rejected_total" in text
    # unknown paths share one label: no unbounded label values
    client.get("/no/such/path/12345")
    text = client.get("/metrics").text
    routes = set(re.findall(r'route="([^"]*)"', text))
    assert "other" in routes and not any("such" in r for r in routes), routes


def test_every_request_is_one_json_log_line_with_its_id(client, server_process):
    proc, _ = server_process
    rid = f"log-test-{time.time_ns()}"
    resp = client.post("/v1/curves", json={"points": [[0, 0]]}, headers={"X-Request-ID": rid})
    assert resp.headers["x-request-id"] == rid
    assert resp.json()["instance"] == f"urn:kcurve:request:{rid}"
    log = Path(proc.log_path)  # type: ignore[attr-defined]
    deadline = time.monotonic() + 5
    record = None
    while record is None and time.monotonic() < deadline:
        for line in log.read_text().splitlines():
            data = json.loads(line)  # every line is JSON
            if data.get("request_id") == rid:
                record = data
        time.sleep(0.05)
    assert record is not None
    assert record["status"] == 422 and record["path"] == "/v1/curves" and record["method"] == "POST"
    assert record["ms"] >= 0 and record["level"] == "info" and record["time"].endswith("Z")
