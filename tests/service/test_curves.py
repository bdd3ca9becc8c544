import json

import httpx
import numpy as np
import pytest

from tests.service.live import start_server, stop_server

pytestmark = pytest.mark.live

EXAMPLE = {"points": [[-1, 0], [0, 1], [1, 0], [2, 1]]}


def assert_problem(resp, status, kind, pointer=None):
    assert resp.status_code == status, resp.text
    assert resp.headers["content-type"].startswith("application/problem+json")
    body = resp.json()
    assert body["status"] == status
    assert body["type"].endswith("/" + kind)
    assert body["title"] and body["detail"]
    assert body["instance"].startswith("urn:kcurve:request:")
    if pointer is not None:
        assert pointer in [e["pointer"] for e in body["errors"]], body
    return body


def test_fit_returns_segments_svg_diagnostics_and_state(client):
    resp = client.post("/v1/curves", json=EXAMPLE)
    assert resp.status_code == 200
    body = resp.json()
    mid = body["segments"][0]["points"][1]
    assert abs(mid[0] + 0.08187) < 5e-6 and abs(mid[1] - 1.71183) < 5e-6
    assert body["svg"]["path"].startswith("M -1 0 Q")
    d = body["diagnostics"]
    assert d["converged"] and d["off_point_peaks"] == []
    assert [p["point"] for p in d["peaks"]] == [1, 2]
    assert body["state"]["version"] == 1


def test_warm_start_state_round_trips_through_the_api(client):
    first = client.post("/v1/curves", json=EXAMPLE).json()
    moved = {"points": [[-1, 0], [0, 1.05], [1, 0], [2, 1]], "state": first["state"]}
    body = client.post("/v1/curves", json=moved).json()
    assert body["diagnostics"]["warm_start"] == "used"
    assert body["diagnostics"]["converged"]


def test_closed_curve_through_the_api(client):
    body = client.post("/v1/curves", json={"points": [[0, 0], [2, 0], [2, 1], [0, 2]], "closed": True}).json()
    assert len(body["segments"]) == 4
    assert body["svg"]["path"].endswith("Z")


def test_request_id_is_echoed_and_named_in_problems(client):
    resp = client.post("/v1/curves", json={"points": [[0, 0]]}, headers={"X-Request-ID": "abc-123"})
    assert resp.headers["x-request-id"] == "abc-123"
    assert resp.json()["instance"] == "urn:kcurve:request:abc-123"


def test_malformed_json_is_a_400_problem(client):
    resp = client.post(
        "/v1/curves", content=b'{"points": [[1, 2],', headers={"content-type": "application/json"}
    )
    assert_problem(resp, 400, "malformed-json", "/")


def test_closed_zero_is_not_a_boolean(client):
    resp = client.post("/v1/curves", json={**EXAMPLE, "closed": 0})
    assert_problem(resp, 422, "validation-error", "/closed")


@pytest.mark.parametrize("bad", ["NaN", "Infinity", "-Infinity", "1e400"])
def test_non_finite_numbers_are_rejected_with_the_field(client, bad):
    raw = '{"points": [[0, 0], [1, ' + bad + "], [2, 0]]}"
    resp = client.post("/v1/curves", content=raw.encode(), headers={"content-type": "application/json"})
    assert_problem(resp, 422, "validation-error", "/points/1/1")


def test_string_coordinate_is_a_type_error(client):
    resp = client.post("/v1/curves", json={"points": [[0, 0], [1, "2"]]})
    assert_problem(resp, 422, "validation-error", "/points/1/1")


def test_unknown_option_is_rejected_by_name(client):
    resp = client.post("/v1/curves", json={**EXAMPLE, "options": {"tolerence": 1e-9}})
    assert_problem(resp, 422, "validation-error", "/options/tolerence")


def test_unknown_top_level_field_is_rejected(client):
    resp = client.post("/v1/curves", json={**EXAMPLE, "colour": "red"})
    assert_problem(resp, 422, "validation-error", "/colour")


def test_unknown_family_gets_a_clear_422(client):
    body = assert_problem(client.post("/v1/curves", json={**EXAMPLE, "family": "bspline"}), 422,
                          "validation-error", "/family")  # fmt: skip
    assert "unknown family" in body["detail"] and "hermite" in body["detail"]


def test_too_few_points(client):
    assert_problem(client.post("/v1/curves", json={"points": [[0, 0]]}), 422, "invalid-points", "/points")
    assert_problem(client.post("/v1/curves", json={"points": [[0, 0], [1, 1]], "closed": True}), 422,
                   "invalid-points", "/points")  # fmt: skip


def test_degenerate_input_names_the_indices(client):
    body = assert_problem(client.post("/v1/curves", json={"points": [[0, 0], [2, 0], [1, 0]]}), 422,
                          "degenerate-input", "/points")  # fmt: skip
    assert body["indices"] == [1]


def test_wrong_media_type_is_415(client):
    resp = client.post("/v1/curves", content=json.dumps(EXAMPLE), headers={"content-type": "text/plain"})
    assert_problem(resp, 415, "unsupported-media-type")


def test_unknown_route_is_a_404_problem(client):
    assert_problem(client.get("/v2/nothing"), 404, "not-found")


def test_health_and_readiness(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    assert client.get("/readyz").json() == {"status": "ready"}


def test_ten_thousand_points_are_accepted_and_one_more_is_413(client):
    n = 10_001
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.c_[np.cos(ang), np.sin(ang)].round(6).tolist()
    body = assert_problem(
        client.post("/v1/curves", json={"points": pts, "closed": True}), 413, "limit-exceeded"
    )
    assert body["limit"] == 10_000 and body["actual"] == n


def test_small_limits_are_configurable():
    proc, url = start_server({"KCURVE_MAX_POINTS": "5", "KCURVE_MAX_BODY_BYTES": "2048",
                              "KCURVE_MAX_CONCURRENCY": "1", "KCURVE_MAX_QUEUE": "0"})  # fmt: skip
    try:
        with httpx.Client(base_url=url, timeout=30) as c:
            pts = [[i, (i % 2) * 1.0] for i in range(6)]
            body = assert_problem(c.post("/v1/curves", json={"points": pts}), 413, "limit-exceeded")
            assert body["limit"] == 5
            big = {"points": [[0.123456789, 0.987654321]] * 200}
            body = assert_problem(c.post("/v1/curves", json=big), 413, "limit-exceeded")
            assert body["limit"] == 2048

            # a chunked body (no Content-Length) is counted while it streams in
            def chunks():
                for _ in range(10):
                    yield b" " * 500

            resp = c.post("/v1/curves", content=chunks(), headers={"content-type": "application/json"})
            body = assert_problem(resp, 413, "limit-exceeded")
            assert body["field"] == "body" and body["actual"] > 2048
            schema = c.get("/openapi.json").json()
            assert schema["components"]["schemas"]["CurveRequest"]["properties"]["points"]["maxItems"] == 5
    finally:
        stop_server(proc)


def test_saturation_answers_503_with_retry_after_and_timeouts_504():
    import concurrent.futures

    proc, url = start_server({"KCURVE_MAX_CONCURRENCY": "1", "KCURVE_MAX_QUEUE": "0",
                              "KCURVE_REQUEST_TIMEOUT": "0.3", "KCURVE_RETRY_AFTER": "2"})  # fmt: skip
    # a solve well over the 0.3 s timeout on a fast machine too (session 31: 3,000 points took
    # 0.3–0.45 s, 6,000 take 1–2.2 s)
    n = 6000
    rng = np.random.default_rng(0)
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1 + 0.02 * np.sin(n / 4 * a) + 0.005 * rng.uniform(-1, 1, n)
    slow = {"points": np.c_[r * np.cos(a), r * np.sin(a)].tolist(), "closed": True}
    try:
        with httpx.Client(base_url=url, timeout=60) as c, concurrent.futures.ThreadPoolExecutor(4) as pool:
            futures = [pool.submit(c.post, "/v1/curves", json=slow) for _ in range(4)]
            codes = sorted(f.result().status_code for f in futures)
            resps = [f.result() for f in futures]
        assert 504 in codes and 503 in codes, codes
        for resp in resps:
            if resp.status_code == 503:
                assert resp.headers["retry-after"] == "2"
                assert_problem(resp, 503, "saturated")
            if resp.status_code == 504:
                assert_problem(resp, 504, "timeout")
    finally:
        stop_server(proc)


@pytest.mark.parametrize(
    ("family", "options", "kind"),
    [("epsilon", {"a": 0.8}, "cubic"), ("epsilon-trig", {"a": [0.7, 0.8, 0.9, 0.7, 0.8, 0.7]}, "trig"),
     ("rational", {"weights": "clamped", "tension": 1.2}, "rational"), ("rational", {"weights": [2.0] * 6}, "rational")],
)  # fmt: skip
def test_every_family_is_reachable(client, family, options, kind):
    pts = [[0, 0], [1, 0.2], [2, 1.5], [1.2, 2.2], [0.1, 1.8], [-0.5, 1.0]]
    resp = client.post(
        "/v1/curves", json={"points": pts, "closed": True, "family": family, "options": options}
    )
    assert resp.status_code == 200, resp.text
    body = resp.json()
    assert body["family"] == family
    assert {s["type"] for s in body["segments"]} == {kind}
    assert body["diagnostics"]["max_interpolation_error"] < 1e-9
    cubic = client.post("/v1/curves", json={"points": pts, "closed": True, "family": family, "options": options,
                                            "output": "cubic"}).json()  # fmt: skip
    assert {s["type"] for s in cubic["segments"]} == {"cubic"}
    assert cubic["diagnostics"]["cubic_error"] < 1e-5


def test_raised_tension_is_reported(client):
    """A star whose clamped weights need a higher tension (tests/solver/test_families.py):
    the answer says so in diagnostics.tension_scale and a note."""
    from tests.solver.test_family_properties import _sample

    rng = np.random.default_rng(2026)
    star = [_sample(rng, True) for _ in range(16)][15]
    resp = client.post("/v1/curves", json={"points": star.tolist(), "closed": True, "family": "rational"})
    assert resp.status_code == 200, resp.text
    d = resp.json()["diagnostics"]
    assert d["converged"] and d["tension_scale"] > 1.0 and d["off_point_peaks"] == []
    assert any("tension was raised" in note for note in d["notes"])
    plain = client.post("/v1/curves", json={"points": star.tolist(), "closed": True, "family": "kappa"})
    assert plain.json()["diagnostics"]["tension_scale"] == 1.0


def test_family_options_are_checked_by_name(client):
    pts = [[0, 0], [1, 0.2], [2, 1.5], [1.2, 2.2]]
    body = {"points": pts, "closed": True, "family": "epsilon", "options": {"a": [0.7, 0.7, 1.5, 0.7]}}
    assert_problem(client.post("/v1/curves", json=body), 422, "invalid-option", "/options/a/2")
    body = {"points": pts, "closed": True, "family": "kappa", "options": {"a": 0.7}}
    assert_problem(client.post("/v1/curves", json=body), 422, "invalid-option", "/options/a")
    body = {"points": pts, "closed": True, "family": "rational", "options": {"weights": "round"}}
    assert_problem(client.post("/v1/curves", json=body), 422, "validation-error")


def test_corners_through_the_api(client):
    pts = [[0, 0], [1, 0.2], [2, 1.5], [1.2, 2.2], [0.1, 1.8], [-0.5, 1.0]]
    opts = {"corners": [False, False, True, False, False, False], "a": 0.8}
    body = client.post(
        "/v1/curves", json={"points": pts, "closed": True, "family": "epsilon", "options": opts}
    ).json()
    assert body["diagnostics"]["corners"] == [2]
    assert [j["index"] for j in body["diagnostics"]["joins"] if j["corner"]] == [4]
    bad = {"points": pts, "closed": True, "options": {"corners": [True]}}
    assert_problem(client.post("/v1/curves", json=bad), 422, "invalid-option", "/options/corners")


def test_hermite_through_the_api(client):
    pts = [[0, 0], [1, 0.2], [2, 1.5], [1.2, 2.2], [0.1, 1.8], [-0.5, 1.0]]
    plain = client.post("/v1/curves", json={"points": pts, "closed": True, "family": "hermite"}).json()
    assert plain["diagnostics"]["converged"] and {s["type"] for s in plain["segments"]} == {"cubic"}
    k = abs(plain["diagnostics"]["points"][3]["curvature"]) * 1.1
    opts = {"curvatures": [None, None, None, k, None, None]}
    body = client.post(
        "/v1/curves", json={"points": pts, "closed": True, "family": "hermite", "options": opts}
    ).json()
    assert abs(abs(body["diagnostics"]["points"][3]["curvature"]) - k) <= 1e-9 * k
    bad = {"points": pts, "closed": True, "family": "hermite", "options": {"tangents": [0.0]}}
    assert_problem(client.post("/v1/curves", json=bad), 422, "invalid-option", "/options/tangents")
