"""The usable CPU count: affinity capped by a cgroup CPU quota, read from fake cgroup trees."""

from __future__ import annotations

from pathlib import Path

import pytest

from solver import cpus


def _tree(tmp_path: Path, files: dict[str, str], membership: str | None) -> tuple[Path, Path]:
    root = tmp_path / "cgroup"
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    root.mkdir(exist_ok=True)
    proc = tmp_path / "proc-self-cgroup"
    if membership is not None:
        proc.write_text(membership)
    return root, proc


@pytest.mark.parametrize(
    ("files", "membership", "quota"),
    [
        # cgroup v2 inside a container (docker run --cpus 2): its own cgroup is "/"
        ({"cpu.max": "200000 100000\n"}, "0::/\n", 2.0),
        # v2 without a limit
        ({"cpu.max": "max 100000\n"}, "0::/\n", None),
        # v2 on a host: the process's cgroup and a tighter parent (a Kubernetes pod's 1.5 CPUs)
        ({"kubepods/pod1/cpu.max": "max 100000\n", "kubepods/cpu.max": "150000 100000\n"},
         "0::/kubepods/pod1\n", 1.5),
        # cgroup v1 (a hybrid host: the unified line says nothing about the cpu controller)
        ({"cpu,cpuacct/cpu.cfs_quota_us": "300000\n", "cpu,cpuacct/cpu.cfs_period_us": "100000\n"},
         "4:memory:/\n2:cpu,cpuacct:/\n0::/\n", 3.0),
        # v1 without a limit (-1)
        ({"cpu/cpu.cfs_quota_us": "-1\n", "cpu/cpu.cfs_period_us": "100000\n"}, "1:cpu:/\n", None),
        # no membership file: the root's own files, as a container shows them
        ({"cpu.max": "50000 100000\n"}, None, 0.5),
        # unreadable or malformed files are no limit
        ({"cpu.max": "garbage\n"}, "0::/\n", None),
        ({}, "0::/\n", None),
    ],
)
def test_the_cgroup_quota_is_read_as_container_runtimes_write_it(tmp_path, files, membership, quota):
    root, proc = _tree(tmp_path, files, membership)
    assert cpus.cgroup_quota(root, proc) == quota


def test_usable_cpus_are_the_affinity_capped_by_the_quota_rounded_up(tmp_path, monkeypatch):
    monkeypatch.setattr(cpus.os, "sched_getaffinity", lambda pid: set(range(64)))
    root, proc = _tree(tmp_path, {"cpu.max": "150000 100000\n"}, "0::/\n")
    assert cpus.usable_cpus(root, proc) == 2  # 1.5 CPUs of quota: two run at once
    root, proc = _tree(tmp_path / "b", {"cpu.max": "max 100000\n"}, "0::/\n")
    assert cpus.usable_cpus(root, proc) == 64
    monkeypatch.setattr(cpus.os, "sched_getaffinity", lambda pid: {3})
    root, proc = _tree(tmp_path / "c", {"cpu.max": "800000 100000\n"}, "0::/\n")
    assert cpus.usable_cpus(root, proc) == 1  # pinned to one CPU: the quota does not add any
    root, proc = _tree(tmp_path / "d", {"cpu.max": "1000 100000\n"}, "0::/\n")
    monkeypatch.setattr(cpus.os, "sched_getaffinity", lambda pid: set(range(8)))
    assert cpus.usable_cpus(root, proc) == 1  # 0.01 CPU: still one


def test_this_machine_has_at_least_one_usable_cpu_and_no_more_than_it_has():
    import os

    assert 1 <= cpus.usable_cpus() <= (os.cpu_count() or 1)
