"""A read-only numba cache directory (read-only root filesystem) is used through a writable copy."""

import os
from pathlib import Path

import solver


def test_a_read_only_cache_dir_is_copied_to_the_temporary_directory(tmp_path, monkeypatch):
    baked = tmp_path / "baked"
    (baked / "abc").mkdir(parents=True)
    (baked / "abc" / "kernel.nbi").write_bytes(b"index")
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == baked else real_access(p, mode))
    used = Path(solver._writable(str(baked)))
    assert used != baked and used.parent == tmp_path / "tmp"
    assert (used / "abc" / "kernel.nbi").read_bytes() == b"index"
    assert Path(solver._writable(str(baked))) == used  # copied once, then reused
    # a writable or missing directory is used as it is
    assert solver._writable(str(tmp_path / "missing")) == str(tmp_path / "missing")
    monkeypatch.setattr(os, "access", real_access)
    assert solver._writable(str(baked)) == str(baked)
