"""How many CPUs this process may use: its CPU affinity, capped by its cgroup's CPU quota.

``os.cpu_count()`` counts the machine's CPUs. In a container limited to 2 CPUs on a 64-core
node (``docker run --cpus 2``, a Kubernetes CPU limit) it still says 64, and one solve worker
per CPU would start 64 worker processes, each loading the compiled kernels (~375 MB resident
here, warmed from the cache), to share two CPUs' time. The quota is read as the container
runtimes write it: cgroup v2's ``cpu.max`` (``"<quota> <period>"``, or ``"max <period>"`` for
none) of the process's cgroup and each cgroup above it, or cgroup v1's ``cpu.cfs_quota_us`` /
``cpu.cfs_period_us`` (−1: none); a fractional quota (1.5 CPUs) counts as the CPUs it touches
(2).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

CGROUP_ROOT = Path("/sys/fs/cgroup")
PROC_CGROUP = Path("/proc/self/cgroup")


def usable_cpus(root: Path = CGROUP_ROOT, membership: Path = PROC_CGROUP) -> int:
    """The CPUs this process may run on (affinity), at most its cgroup CPU quota, at least 1."""
    try:
        count = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on Linux
        count = os.cpu_count() or 1
    quota = cgroup_quota(root, membership)
    if quota is not None:
        count = min(count, math.ceil(quota))
    return max(1, count)


def cgroup_quota(root: Path = CGROUP_ROOT, membership: Path = PROC_CGROUP) -> float | None:
    """The smallest CPU quota (in CPUs) on the process's cgroup path, or None where there is none."""
    try:
        lines = membership.read_text().splitlines()
    except OSError:
        lines = []
    quotas: list[float] = []
    for line in lines:
        hierarchy, _, rest = line.partition(":")
        controllers, _, path = rest.partition(":")
        rel = path.strip().lstrip("/")
        if hierarchy == "0" and controllers == "":  # cgroup v2: the unified hierarchy
            quotas += [q for d in _ancestors(root, rel) if (q := _v2_quota(d / "cpu.max")) is not None]
        elif "cpu" in controllers.split(","):  # cgroup v1: the cpu controller's hierarchy
            base = root / controllers
            base = base if base.is_dir() else root / "cpu"
            quotas += [q for d in _ancestors(base, rel) if (q := _v1_quota(d)) is not None]
    if not lines:  # no membership to read: the root's own files, as a container shows them
        quotas += [q for q in (_v2_quota(root / "cpu.max"), _v1_quota(root / "cpu")) if q is not None]
    return min(quotas) if quotas else None


def _ancestors(base: Path, rel: str) -> list[Path]:
    """``base / rel`` and each directory above it up to ``base`` (a container sees its own cgroup as ``/``)."""
    parts = [p for p in rel.split("/") if p]
    return [base.joinpath(*parts[:k]) for k in range(len(parts), -1, -1)]


def _v2_quota(path: Path) -> float | None:
    try:
        fields = path.read_text().split()
    except OSError:
        return None
    if len(fields) != 2 or fields[0] == "max":
        return None
    try:
        quota, period = float(fields[0]), float(fields[1])
    except ValueError:
        return None
    return quota / period if quota > 0 and period > 0 else None


def _v1_quota(directory: Path) -> float | None:
    try:
        quota = int((directory / "cpu.cfs_quota_us").read_text())
        period = int((directory / "cpu.cfs_period_us").read_text())
    except (OSError, ValueError):
        return None
    return quota / period if quota > 0 and period > 0 else None
