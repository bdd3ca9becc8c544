"""Solver exceptions: one class per thing a caller can do about the failure."""

from __future__ import annotations

from collections.abc import Sequence


class SolverError(Exception):
    """Base class of every error the solver raises on purpose."""

    reason: str = "solver-error"

    def __init__(self, message: str, *, field: str = "points", indices: Sequence[int] = ()) -> None:
        super().__init__(message)
        self.field = field
        self.indices = [int(i) for i in indices]

    def __reduce__(self) -> tuple[object, ...]:
        """Pickle with the keyword fields (solves may run in worker processes)."""
        return (_rebuild, (type(self), str(self), self.field, self.indices))


def _rebuild(cls: type[SolverError], message: str, field: str, indices: list[int]) -> SolverError:
    return cls(message, field=field, indices=indices)


class InvalidPointsError(SolverError, ValueError):
    """The points are malformed: wrong shape, non-finite, too few after merging."""

    reason = "invalid-points"


class InvalidOptionError(SolverError, ValueError):
    """An option or the warm-start state has a bad name, type or value."""

    reason = "invalid-option"


class DegenerateCurveError(SolverError, ValueError):
    """The input is valid but the family cannot represent a curve through it."""

    reason = "degenerate-input"


class NonFiniteResultError(SolverError, ArithmeticError):
    """The solve produced a non-finite number; never returned to a caller as a value."""

    reason = "non-finite-result"
