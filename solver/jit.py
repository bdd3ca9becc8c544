"""Helpers for calls between compiled (numba) functions.

numba types a literal argument of a call between compiled functions as a type of its own
(``Literal[bool](True)``, ``Literal[int](0)``) and compiles the callee, with everything it
calls, once more for each such value. Calls that pass a constant flag or count to a large
callee pass ``runtime_bool(True)`` / ``runtime_int(0)`` instead: the callee is compiled once
for ``bool`` / ``int64`` and runs the same code. The solve's call tree had been compiled three
times over (the workers' cold warm-up: 191–208 s → 128–150 s in session 35, the same numbers
out).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def runtime_bool(value: bool) -> bool:
    """``value`` typed as ``bool``, not as the literal it is."""
    return bool(np.bool_(value))


@njit(cache=True)
def runtime_int(value: int) -> int:
    """``value`` typed as ``int64``, not as the literal it is."""
    return int(np.int64(value))
