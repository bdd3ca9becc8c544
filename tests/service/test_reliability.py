"""Overload, SIGTERM under load, slow bodies and a corpus of bad inputs, against live servers."""

from __future__ import annotations

import json
import signal
import socket
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.service.live import start_server, stop_server
from tests.service.test_curves import assert_problem
from tests.service.test_observability import metric

pytestmark = pytest.mark.live


def slow_body(n: int = 5000) -> dict:
    """A closed wavy curve whose solve takes about a second here."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 100 + 10 * np.sin(40 * t)
    return {"points": np.column_stack([r * np.cos(t), r * np.sin(t)]).round(6).tolist(), "closed": True}


def fire(url: str, body: dict, count: int) -> list[tuple[float, httpx.Response | Exception]]:
    """``count`` concurrent POST /v1/curves; (seconds until answered, response or error) each."""
    out: list[tuple[float, httpx.Response | Exception]] = [(0.0, RuntimeError("not run"))] * count
    start = time.monotonic()

    def one(i: int) -> None:
        try:
            resp = httpx.post(url + "/v1/curves", json=body, timeout=60)
            out[i] = (time.monotonic() - start, resp)
        except httpx.HTTPError as exc:
            out[i] = (time.monotonic() - start, exc)

    threads = [threading.Thread(target=one, args=(i,)) for i in range(count)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    return out


def test_beyond_the_concurrency_limit_requests_get_503_with_retry_after_at_once():
    proc, url = start_server({"KCURVE_MAX_CONCURRENCY": "1", "KCURVE_MAX_QUEUE": "1"})
    try:
        results = fire(url, slow_body(), 6)
        ok = [(t, r) for t, r in results if isinstance(r, httpx.Response) and r.status_code == 200]
        busy = [(t, r) for t, r in results if isinstance(r, httpx.Response) and r.status_code == 503]
        assert len(ok) >= 1 and len(busy) >= 3, [(t, getattr(r, "status_code", r)) for t, r in results]
        assert len(ok) + len(busy) == 6  # nothing else: no 5xx, no hang
        for _, r in busy:
            body = assert_problem(r, 503, "saturated")
            assert r.headers["retry-after"] == "1" and body["retry_after"] == 1
        # refused at once: every 503 came back before the first solve finished
        assert max(t for t, _ in busy) < min(t for t, _ in ok)
        # and the server still serves
        assert httpx.post(url + "/v1/curves", json={"points": [[0, 0], [1, 1], [2, 0]]}).status_code == 200
    finally:
        stop_server(proc)


def test_sigterm_under_load_finishes_in_flight_refuses_new_and_exits_0():
    proc, url = start_server({})
    try:
        port = int(url.rsplit(":", 1)[1])
        results: list[tuple[float, httpx.Response | Exception]] = []
        runner = threading.Thread(target=lambda: results.extend(fire(url, slow_body(), 2)))
        runner.start()
        time.sleep(0.4)  # both requests are in flight
        proc.send_signal(signal.SIGTERM)
        refused = False
        deadline = time.monotonic() + 10  # the solves hold the GIL: the stop takes a tick or two
        while not refused and time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                time.sleep(0.1)
            except OSError:
                refused = True  # the listener is closed: new connections are refused
        assert refused
        assert runner.is_alive()  # ... while the in-flight requests are still being served
        runner.join(timeout=60)
        assert [getattr(r, "status_code", r) for _, r in results] == [200, 200]
        assert proc.wait(timeout=35) == 0
    finally:
        if proc.poll() is None:
            stop_server(proc)


def test_a_slow_body_gets_408_and_the_server_keeps_serving():
    proc, url = start_server({"KCURVE_BODY_TIMEOUT": "1"})
    try:
        port = int(url.rsplit(":", 1)[1])
        with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
            s.sendall(b"POST /v1/curves HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                      b"Content-Length: 100\r\n\r\n{\"points\":")  # fmt: skip
            s.settimeout(10)
            chunks = []
            while chunk := s.recv(65536):
                chunks.append(chunk)
            reply = b"".join(chunks).decode()
        assert reply.startswith("HTTP/1.1 408"), reply[:200]
        body = json.loads(reply.split("\r\n\r\n", 1)[1])
        assert body["type"].endswith("/body-timeout") and body["field"] == "body"
        assert httpx.get(url + "/healthz").status_code == 200
    finally:
        stop_server(proc)


BAD = [
    # (description, content type, body, status, problem type)
    ("NaN literal", "application/json", '{"points": [[NaN, 0], [1, 1]]}', 422, "validation-error"),
    ("Infinity literal", "application/json", '{"points": [[Infinity, 0], [1, 1]]}', 422, "validation-error"),
    ("overflowing number", "application/json", '{"points": [[1e999, 0], [1, 1]]}', 422, "validation-error"),
    ("deep nesting", "application/json", '{"points": ' + "[" * 50_000 + "]" * 50_000 + "}", 400, None),
    ("truncated JSON", "application/json", '{"points": [[0, 0], [1', 400, "malformed-json"),
    ("not JSON", "application/json", "points=1,2", 400, "malformed-json"),
    ("form body", "application/x-www-form-urlencoded", "points=1", 415, "unsupported-media-type"),
    ("no content type", "", '{"points": [[0, 0], [1, 1]]}', 415, "unsupported-media-type"),
    ("wrong shape", "application/json", '{"points": [[0, 0, 0], [1, 1]]}', 422, "validation-error"),
    ("string numbers", "application/json", '{"points": [["0", "0"], ["1", "1"]]}', 422, "validation-error"),
    ("top-level array", "application/json", "[[0, 0], [1, 1]]", 422, "validation-error"),
]


@pytest.mark.parametrize(("what", "ctype", "body", "status", "kind"), BAD, ids=[b[0] for b in BAD])
def test_bad_input_corpus_is_answered_as_documented(client, what, ctype, body, status, kind):
    headers = {"content-type": ctype} if ctype else {}
    resp = client.post("/v1/curves", content=body.encode(), headers=headers)
    assert resp.status_code == status, (what, resp.text[:300])
    assert resp.headers["content-type"].startswith("application/problem+json")
    if kind:
        assert resp.json()["type"].endswith("/" + kind)


def test_oversized_bodies_and_image_bombs_are_413(client):
    big = b'{"points": [' + b"[0.0, 0.0]," * 900_000 + b"[1, 1]]}"
    assert_problem(client.post("/v1/curves", content=big, headers={"content-type": "application/json"}),
                   413, "limit-exceeded")  # fmt: skip
    from tests.service.test_vectorize_api import png_header_only

    assert_problem(client.post("/v1/vectorize", content=png_header_only(60_000, 60_000),
                               headers={"content-type": "image/png"}), 413, "limit-exceeded")  # fmt: skip


def rss_kib(pid: int) -> int:
    """Resident set size of process ``pid`` (Linux /proc)."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def test_saturation_for_a_bounded_time_has_no_5xx_but_503_and_flat_memory():
    from tests.raster import images

    proc, url = start_server({"KCURVE_MAX_CONCURRENCY": "2", "KCURVE_MAX_QUEUE": "4"})
    statuses: dict[int, int] = {}
    lock = threading.Lock()
    stop = threading.Event()
    star = images.png(images.filled_star(200, centre=(100.0, 100.0), outer=80.0, inner=35.0)[0])
    curve = {"points": slow_body(200)["points"], "closed": True}

    def client_loop(k: int) -> None:
        with httpx.Client(base_url=url, timeout=30) as c:
            i = 0
            while not stop.is_set():
                i += 1
                if (i + k) % 4 == 0:
                    r = c.post("/v1/vectorize", content=star, headers={"content-type": "image/png"})
                else:
                    r = c.post("/v1/curves", json=curve)
                with lock:
                    statuses[r.status_code] = statuses.get(r.status_code, 0) + 1

    try:
        threads = [threading.Thread(target=client_loop, args=(k,)) for k in range(12)]
        for th in threads:
            th.start()
        time.sleep(4.0)  # warm: caches, allocator, every code path touched
        samples = []
        t_end = time.monotonic() + 20.0
        while time.monotonic() < t_end:
            samples.append(rss_kib(proc.pid))
            time.sleep(0.25)
        stop.set()
        for th in threads:
            th.join(timeout=60)
        tenth = max(1, len(samples) // 10)
        first, last = np.mean(samples[:tenth]), np.mean(samples[-tenth:])
        assert set(statuses) <= {200, 503}, statuses
        assert statuses.get(200, 0) > 50 and statuses.get(503, 0) > 0, statuses  # saturated, still serving
        print(
            f"saturation: {statuses}, RSS first tenth {first / 1024:.1f} MiB, last tenth {last / 1024:.1f} MiB"
        )
        assert last <= 1.10 * first, (first, last)
    finally:
        stop.set()
        stop_server(proc)


def worker_pids(server_pid: int) -> list[int]:
    """The solve pool's worker processes (spawned children running multiprocessing's spawn_main)."""
    out = []
    for task in Path(f"/proc/{server_pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ")
            if b"spawn_main" in cmdline:
                out.append(int(child))
    return out


def test_a_worker_killed_mid_request_gives_a_clear_5xx_and_the_pool_recovers():
    import os

    proc, url = start_server({"KCURVE_MAX_CONCURRENCY": "2"})
    try:
        pids = worker_pids(proc.pid)
        assert len(pids) == 2
        results: list[tuple[float, httpx.Response | Exception]] = []
        runner = threading.Thread(target=lambda: results.extend(fire(url, slow_body(), 1)))
        runner.start()
        time.sleep(0.5)  # the solve is running in a worker
        for pid in pids:
            os.kill(pid, signal.SIGKILL)
        runner.join(timeout=30)
        assert not runner.is_alive()  # answered, not hung
        ((_, resp),) = results
        assert isinstance(resp, httpx.Response)
        body = assert_problem(resp, 503, "worker-lost")
        assert resp.headers["retry-after"] == "1" and "restarted" in body["detail"]
        # the pool is rebuilt: the next requests succeed, in new workers
        ok = httpx.post(url + "/v1/curves", json={"points": [[0, 0], [1, 1], [2, 0]]}, timeout=60)
        assert ok.status_code == 200 and ok.json()["diagnostics"]["converged"]
        assert set(worker_pids(proc.pid)).isdisjoint(pids)
        assert httpx.post(url + "/v1/curves", json=slow_body(300), timeout=60).status_code == 200
        assert metric(httpx.get(url + "/metrics").text, "kcurve_pool_worker_restarts_total") == 2
    finally:
        stop_server(proc)
