"""Functions the pool and batch tool tests run in spawned worker processes (importable there)."""

from __future__ import annotations

import os
import time
from typing import Any

from service import batch as cli


def crash_or_hang(job: cli.Job, options: dict[str, Any]) -> cli.Outcome:
    """``crash.*`` ends its worker process, ``hang.*`` runs for two minutes, others convert."""
    if job.source.stem == "crash":
        os._exit(9)
    if job.source.stem == "hang":
        time.sleep(120)
    return cli.run_local(job, options)


def slow_start() -> None:
    """An initializer that warms up for a minute."""
    time.sleep(60)
