"""kcurve solver: κ-curves and their family, numpy in, :class:`Curve` out. No HTTP here.

Compiled kernels are cached on disk by numba, which checks only the timestamp of the file
that defines a function, not of the modules whose functions it inlines; so, unless
``NUMBA_CACHE_DIR`` is set (the container sets it for its baked cache), the cache lives in a
directory named by a hash of every solver source (subpackages included), and editing any of
them starts afresh.

Compiled functions pass constant flags and counts to large compiled callees through
:mod:`solver.jit` (``runtime_bool(True)``), so that numba compiles each callee once.

numba refuses to decorate a cached function at all when its cache directory is not writable
(a read-only root filesystem): a cache directory that exists but is read-only is then copied
once into the temporary directory (an emptyDir or tmpfs in the container) and used from there.
"""

import hashlib
import os
import shutil
import tempfile
from pathlib import Path


def _cache_dir() -> str:
    here = Path(__file__).resolve().parent
    digest = hashlib.sha1()
    for src in sorted(here.rglob("*.py")):  # subpackages too: raster's kernels inline each other's
        digest.update(src.relative_to(here).as_posix().encode())
        digest.update(src.read_bytes())
    return str(here.parent / ".numba-cache" / digest.hexdigest()[:16])


def _writable(path: str) -> str:
    target = Path(path)
    if not target.is_dir() or os.access(target, os.W_OK):
        return path
    copy = Path(tempfile.gettempdir()) / f"kcurve-numba-cache-{os.getuid()}"
    try:
        if not copy.is_dir():
            staging = Path(tempfile.mkdtemp(prefix="kcurve-numba-", dir=copy.parent))
            shutil.copytree(target, staging, dirs_exist_ok=True)
            try:
                staging.rename(copy)  # atomic: concurrent workers see a whole copy or none
            except OSError:
                shutil.rmtree(staging, ignore_errors=True)
    except OSError:
        return path
    return str(copy)


os.environ["NUMBA_CACHE_DIR"] = _writable(os.environ.get("NUMBA_CACHE_DIR") or _cache_dir())

from solver.curve import Curve, CurveState, Diagnostics, Join, Peak, PointReport  # noqa: E402
from solver.errors import (  # noqa: E402
    DegenerateCurveError,
    InvalidOptionError,
    InvalidPointsError,
    NonFiniteResultError,
    SolverError,
)
from solver.fitting import FAMILIES, PLANNED_FAMILIES, fit  # noqa: E402
from solver.options import Options  # noqa: E402

__all__ = [
    "FAMILIES",
    "PLANNED_FAMILIES",
    "Curve",
    "CurveState",
    "DegenerateCurveError",
    "Diagnostics",
    "InvalidOptionError",
    "InvalidPointsError",
    "Join",
    "NonFiniteResultError",
    "Options",
    "Peak",
    "PointReport",
    "SolverError",
    "fit",
]
