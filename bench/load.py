"""Throughput and latency of the real server under load (wrk from Debian, driven from here).

For 1 and 2 uvicorn workers, at concurrency 1, 8 and 32 (wrk connections, 2 threads), for
``GET /healthz`` and for ``POST /v1/curves`` with a 20-point closed κ-curve: requests per
second, p50 and p99 latency, non-2xx answers, and the solve endpoint's rate as a share of
/healthz's on the same server. Target (issue 5): the solve endpoint sustains at least half the
/healthz rate with p99 under 50 ms at concurrency 32. The load generator shares the machine's
cores with the server (2 here), so absolute figures are a floor.

Run: ``.venv/bin/python bench/load.py [seconds per cell, default 5]`` (needs ``wrk``: apt-get install wrk).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.service.live import start_server, stop_server  # noqa: E402

LUA = """
wrk.method = "POST"
wrk.body = [==[%s]==]
wrk.headers["Content-Type"] = "application/json"
done = function(summary, latency, requests)
  io.write(string.format("KCURVE %%d %%d %%f %%f %%d\\n", summary.requests, summary.duration,
    latency:percentile(50), latency:percentile(99),
    summary.errors.status + summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout))
end
"""

GET_LUA = """
done = function(summary, latency, requests)
  io.write(string.format("KCURVE %d %d %f %f %d\\n", summary.requests, summary.duration,
    latency:percentile(50), latency:percentile(99),
    summary.errors.status + summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout))
end
"""


def curve_body() -> str:
    t = np.linspace(0, 2 * np.pi, 20, endpoint=False)
    r = 100 + 20 * np.sin(3 * t)
    pts = np.column_stack([r * np.cos(t), r * np.sin(t)]).round(3).tolist()
    return json.dumps({"points": pts, "closed": True})


def run_wrk(url: str, script: str, connections: int, seconds: int) -> tuple[float, float, float, int]:
    with tempfile.NamedTemporaryFile("w", suffix=".lua", delete=False) as f:
        f.write(script)
        path = f.name
    cmd = ["wrk", "-t", str(min(2, connections)), "-c", str(connections), "-d", f"{seconds}s",
           "--timeout", "10s", "-s", path, url]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    Path(path).unlink()
    m = re.search(r"KCURVE (\d+) (\d+) ([\d.]+) ([\d.]+) (\d+)", out)
    if not m:
        raise RuntimeError(out)
    n, us, p50, p99, errors = int(m[1]), int(m[2]), float(m[3]), float(m[4]), int(m[5])
    return n / (us / 1e6), p50 / 1e3, p99 / 1e3, errors


def main() -> None:
    if not shutil.which("wrk"):
        raise SystemExit("wrk not found: apt-get install wrk")
    seconds = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    post = LUA % curve_body()
    print(
        f"{'workers':>7} {'conc':>4}  {'route':12} {'req/s':>8} {'p50 ms':>7} {'p99 ms':>7} {'errors':>6}   solve/healthz"
    )
    for workers in (1, 2):
        proc, url = start_server({"KCURVE_WORKERS": str(workers), "KCURVE_MAX_QUEUE": "64"})
        try:
            for conc in (1, 8, 32):
                h = run_wrk(url + "/healthz", GET_LUA, conc, seconds)
                s = run_wrk(url + "/v1/curves", post, conc, seconds)
                for name, (rps, p50, p99, err) in (("/healthz", h), ("/v1/curves", s)):
                    ratio = f"{s[0] / h[0]:.2f}" if name == "/v1/curves" else ""
                    print(
                        f"{workers:7d} {conc:4d}  {name:12} {rps:8.0f} {p50:7.2f} {p99:7.2f} {err:6d}   {ratio}"
                    )
        finally:
            stop_server(proc)


if __name__ == "__main__":
    main()
