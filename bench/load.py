"""Throughput and latency of the real server under load (wrk from Debian, driven from here).

For 1 and 2 uvicorn workers, at concurrency 1, 8 and 32 (wrk connections, 2 threads), for
``GET /healthz`` and for ``POST /v1/curves`` with a 20-point closed κ-curve: requests per
second, p50 and p99 latency, non-2xx answers, and the solve endpoint's rate as a share of
/healthz's on the same server. Beside them, the CPU time (user + system, from /proc) per
request of the HTTP processes and of the solve worker processes during the run: what a
request costs where, which is what bounds the ratio when the cores are shared. Target (issue 5): the solve endpoint sustains at least half the
/healthz rate with p99 under 50 ms at concurrency 32. The load generator shares the machine's
cores with the server (2 here), so absolute figures are a floor.

Run: ``.venv/bin/python bench/load.py [seconds per cell, default 5]`` (needs ``wrk``: apt-get install wrk).
"""

from __future__ import annotations

import json
import os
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


def _processes() -> dict[int, tuple[int, float, str]]:
    """Every process: pid -> (parent pid, CPU seconds user + system, command line)."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()  # after "pid (comm) "
        out[int(d.name)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / tick, cmd)
    return out


def tree_cpu(root: int) -> tuple[float, float]:
    """CPU seconds so far of the server under ``root``: its HTTP processes, its solve workers.

    Solve workers are the spawned processes without children of their own (uvicorn's
    server processes, spawned too when there are several, have the workers as children).
    """
    procs = _processes()
    children: dict[int, list[int]] = {}
    for pid, (ppid, _, _) in procs.items():
        children.setdefault(ppid, []).append(pid)
    http = workers = 0.0
    todo = [root]
    while todo:
        pid = todo.pop()
        if pid not in procs:
            continue
        todo.extend(children.get(pid, []))
        _, cpu, cmd = procs[pid]
        if pid != root and "spawn_main" in cmd and not children.get(pid):
            workers += cpu
        elif "resource_tracker" not in cmd:
            http += cpu
    return http, workers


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
        f"{'workers':>7} {'conc':>4}  {'route':12} {'req/s':>8} {'p50 ms':>7} {'p99 ms':>7} {'errors':>6}"
        f"  {'CPU ms/req: http':>16} {'solve':>6}   solve/healthz"
    )
    for workers in (1, 2):
        proc, url = start_server({"KCURVE_WORKERS": str(workers), "KCURVE_MAX_QUEUE": "64"})
        try:
            for conc in (1, 8, 32):
                rows = []
                for path, script in (("/healthz", GET_LUA), ("/v1/curves", post)):
                    before = tree_cpu(proc.pid)
                    rps, p50, p99, err = run_wrk(url + path, script, conc, seconds)
                    after = tree_cpu(proc.pid)
                    count = max(rps * seconds, 1.0)
                    cpu = [(a - b) * 1e3 / count for a, b in zip(after, before, strict=True)]
                    rows.append((path, rps, p50, p99, err, cpu))
                for path, rps, p50, p99, err, (http, solve) in rows:
                    ratio = f"{rows[1][1] / rows[0][1]:.2f}" if path == "/v1/curves" else ""
                    print(
                        f"{workers:7d} {conc:4d}  {path:12} {rps:8.0f} {p50:7.2f} {p99:7.2f} {err:6d}"
                        f"  {http:16.3f} {solve:6.3f}   {ratio}"
                    )
        finally:
            stop_server(proc)


if __name__ == "__main__":
    main()
