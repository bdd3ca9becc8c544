"""Start and stop a real uvicorn server on loopback."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


_CACHE_WARM = False


def _warm_cache(env: dict[str, str]) -> None:
    """Fill the numba cache once per test session, in one process, before any server starts.

    Each solve worker warms up at start-up; with a cold cache (after a change to ``solver/``)
    every worker compiles the kernels at once (~2.5 min in one process on 2 cores), past the
    readiness wait below unless in-process tests that ran first had filled the cache. After
    this the workers load it (~3 s).
    """
    global _CACHE_WARM
    if not _CACHE_WARM:
        subprocess.run([sys.executable, "-c", "from service.runtime import warm; warm()"], cwd=ROOT, env=env,
                       check=True, timeout=900)  # fmt: skip
        _CACHE_WARM = True


def start_server(env_extra: dict[str, str]) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    env = {**os.environ, "KCURVE_HOST": "127.0.0.1", "KCURVE_PORT": str(port), **env_extra}
    _warm_cache(env)
    log = tempfile.NamedTemporaryFile(prefix="kcurve-server-", suffix=".log", delete=False)  # noqa: SIM115
    proc = subprocess.Popen([sys.executable, "-m", "service"], cwd=ROOT, env=env,
                            stdout=log, stderr=subprocess.STDOUT)  # fmt: skip
    log.close()
    proc.log_path = log.name  # type: ignore[attr-defined]
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited: {Path(log.name).read_text()}")
        try:
            if httpx.get(url + "/readyz", timeout=1).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    proc.kill()
    raise RuntimeError("server did not become ready in 120 s")


def stop_server(proc: subprocess.Popen[bytes]) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    Path(proc.log_path).unlink(missing_ok=True)  # type: ignore[attr-defined]
