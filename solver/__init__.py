"""kcurve solver: κ-curves and their family, numpy in, :class:`Curve` out. No HTTP here."""

from solver.curve import Curve, CurveState, Diagnostics, Join, Peak, PointReport
from solver.errors import (
    DegenerateCurveError,
    InvalidOptionError,
    InvalidPointsError,
    NonFiniteResultError,
    SolverError,
)
from solver.fitting import FAMILIES, PLANNED_FAMILIES, fit
from solver.options import Options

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
