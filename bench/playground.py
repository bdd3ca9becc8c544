"""Drag latency: what the playground does while a point is dragged, against the real server.

A 50-point closed κ-curve (and an open one) is sent as the page sends it during a drag: the
moved point shifts a little each time and the previous answer's ``state`` rides along for a
warm start; requests are sequential (the page keeps one in flight). Printed beside a
``GET /healthz`` baseline of the same server in the same run: latency percentiles, solves per
second, and the share of warm starts used. Following the mouse needs about 30 solves/s
(33 ms per round trip). Run: ``.venv/bin/python bench/playground.py``.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.service.live import start_server, stop_server  # noqa: E402

STEPS = 200


def shape(n: int) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 220 + 40 * np.sin(3 * t) + 15 * np.cos(7 * t)
    return np.column_stack([400 + r * np.cos(t), 300 + r * np.sin(t)])


def drag(client: httpx.Client, closed: bool, n: int) -> tuple[list[float], int]:
    pts = shape(n)
    state = None
    times = []
    used = 0
    for k in range(STEPS):
        pts[n // 2] += [0.8 * np.cos(k / 10), 0.8 * np.sin(k / 10)]
        body = {"points": pts.round(2).tolist(), "closed": closed, "family": "kappa", "options": {}}
        if state is not None:
            body["state"] = state
        t = time.perf_counter()
        resp = client.post("/v1/curves", json=body)
        times.append((time.perf_counter() - t) * 1e3)
        data = resp.json()
        assert resp.status_code == 200, data
        used += data["diagnostics"]["warm_start"] == "used"
        state = data["state"]
    return times, used


def line(name: str, times: list[float], used: int | None = None) -> str:
    q = np.percentile(times, [50, 90, 99])
    warm = f", warm starts used {used}/{len(times)}" if used is not None else ""
    return (f"{name:28} p50 {q[0]:6.2f} ms  p90 {q[1]:6.2f} ms  p99 {q[2]:6.2f} ms  "
            f"{1000 / statistics.mean(times):6.0f} per s{warm}")  # fmt: skip


def main() -> None:
    proc, url = start_server({})
    try:
        with httpx.Client(base_url=url, timeout=30) as client:
            client.post("/v1/curves", json={"points": shape(50).tolist(), "closed": True})
            base = []
            for _ in range(STEPS):
                t = time.perf_counter()
                client.get("/healthz")
                base.append((time.perf_counter() - t) * 1e3)
            print(line("GET /healthz (baseline)", base))
            for closed in (True, False):
                times, used = drag(client, closed, 50)
                print(line(f"drag, 50 points, {'closed' if closed else 'open'}", times, used))
                print(f"{'':28} x{statistics.median(times) / statistics.median(base):.1f} the baseline's median; "
                      f"following the mouse needs ≤ 33 ms per round trip")  # fmt: skip
    finally:
        stop_server(proc)


if __name__ == "__main__":
    main()
