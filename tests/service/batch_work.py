"""A work function for the batch tool's local pool tests (importable in its spawned workers)."""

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
