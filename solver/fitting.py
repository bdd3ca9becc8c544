"""The public entry point: ``fit(points, closed, family, **options) -> Curve``.

Stages (each a function below, in order):

1. validate (:func:`solver.points.as_points`) and move to the unit box (:class:`Frame`);
2. merge consecutive duplicates (:func:`solver.points.merge_duplicates`);
3. closed forms for inputs with no curvature: two points (a line) and collinear points;
4. the family's solve through the shared skeleton (:mod:`solver.local_global`),
   cold or warm-started from a :class:`CurveState`;
5. segments back in input coordinates, then diagnostics measured on them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numba import njit

from solver import bases, local_global, rational
from solver.curve import Curve, CurveState, Diagnostics
from solver.diagnostics import (
    FLAT_CURVATURE,
    _poly_joins,
    find_peaks,
    join_arrays,
    joins_from,
    off_point_notes,
    point_reports,
)
from solver.errors import DegenerateCurveError, InvalidOptionError, NonFiniteResultError
from solver.jit import runtime_bool, runtime_int
from solver.options import Options
from solver.points import FloatArray, Frame, IntArray, Merged, as_points, merge_duplicates
from solver.segments import BASIS_TYPES, SegmentSet, poly_derivatives

FAMILIES = ("kappa", "rational", "epsilon", "epsilon-trig", "hermite")
#: Names of families that are planned but not available yet (a clear error, not "unknown").
PLANNED_FAMILIES: tuple[str, ...] = ()
#: The basis kind each family solves with (κ keeps its own hand-reduced primitives).
FAMILY_CODES = {"kappa": local_global.KAPPA, "epsilon": bases.EPSILON, "epsilon-trig": bases.TRIG,
                "rational": bases.RATIONAL}  # fmt: skip
#: Family parameters (per point, or one value for all) each family accepts.
FAMILY_PARAMETERS: dict[str, tuple[str, ...]] = {
    "kappa": (), "epsilon": ("a",), "epsilon-trig": ("a",), "rational": ("weights", "tension"),
    "hermite": ("tangents", "curvatures"),
}  # fmt: skip
#: Every family parameter name (the other options are numerical, :class:`Options`).
FAMILY_OPTION_NAMES = frozenset(name for names in FAMILY_PARAMETERS.values() for name in names)
#: Range [lo, hi) of the shape parameter a and its default ([MIU21] §3 and §4): a = 2/3 is
#: the κ-curve (cubic), a = 1/2 the linear trigonometric curve.
A_RANGE = {"epsilon": (2.0 / 3.0, 1.0), "epsilon-trig": (0.5, 1.0)}
A_DEFAULT = {"epsilon": 2.0 / 3.0, "epsilon-trig": 0.75}
#: Rational weight rules ([YAN21] §6.3); explicit per-point weights are also accepted.
WEIGHT_RULES = {"unit": rational.FIXED, "half-angle": rational.HALF_ANGLE,
                "min-eccentricity": rational.MIN_ECCENTRICITY, "clamped": rational.CLAMPED}  # fmt: skip
#: Factors tried on the tension of automatic rational weights when the rule's own weights
#: give no curve with its maxima at the points (:func:`_raise_tension`).
TENSION_STEPS = (1.1, 1.25, 1.5, 2.0, 3.0)
#: Automatic weights whose Newton solve fails try the raised tensions by Newton alone before
#: any least-squares or Levenberg–Marquardt fallback (:func:`fit`): on the 347-input corpus
#: (published shapes, random closed and open curves) the μ = 1 Newton solve failed on 15 fits,
#: and its dense least-squares fallback, ~10 s for a 39-point curve, rescued μ = 1 on one of
#: them; the other 14 converged at 1.1 by Newton alone in ~0.02 s, after the fallbacks had
#: run in vain. The one fallback-rescued fit now gets 1.1 (reported, as every raised tension).
STAGED_FALLBACKS = True
#: Largest explicit weight and tension accepted (beyond it a segment is its control polygon).
MAX_WEIGHT = 1e6

#: Above this many unknown points the least-squares fallback works on a sparse Jacobian (LSMR).
DENSE_LSQ_POINTS = 60
#: Largest vertex residual (parameter units) a converged curve may show: beyond it a point
#: sits at a curvature minimum, not a maximum (those show residuals of 0.1–1; sliver
#: segments of converged 10,000-point κ-curves reach 1e-4, see README limitations).
VERTEX_SLACK = 1e-3

#: A straight curve farther than this (relative to the diagonal) from a point says how far:
#: the points were within ``collinear_tolerance`` of a line but not on it to rounding.
NEAR_COLLINEAR = 1e-12
#: The note of a straight curve (two points, or collinear ones).
LINE_NOTE = "the points are collinear: the curve is straight and has no curvature maxima"
#: A solve that runs out of iterations with point parameters t this close to their segment's
#: end (0 < min(t, 1 - t) < NEAR_BOUND) is still walking them there: boundary solutions, which
#: the plain iteration approaches only linearly (densely sampled points: a closed 500-point
#: sampling of a smooth curve has ~250 such t at 5,000 steps and converges at ~12,000). Its
#: notes say so, with what to do, instead of a bare ``max-iterations``.
NEAR_BOUND = 1e-3

#: The note of a solve that stopped at a fixed point of the plain iteration (status ``stalled``).
STALLED_NOTE = ("stopped after {iterations} iterations at a fixed point of the plain iteration that is no solution: "
                "every Newton attempt from it failed, and more iterations would not move it; moving the points "
                "slightly, or fewer points, may let it solve")  # fmt: skip

#: Iterations a warm-started solve may take before it is abandoned for a cold start.
WARM_BUDGET = 400

#: Relative variation of |κ| below which a segment counts as an arc of constant curvature.
CONSTANT_CURVATURE = 1e-8

_STATUS = {
    local_global.CONVERGED: "converged",
    local_global.MAX_ITERATIONS: "max-iterations",
    local_global.NON_FINITE: "non-finite",
    local_global.STALLED: "stalled",
}


@dataclass(slots=True)
class _Solved:
    """Unit-box result of stages 3–4."""

    controls: FloatArray  # (m, 3, 2)
    kinds: tuple[str, ...]
    seg_of_point: IntArray  # per distinct point
    t_of_point: FloatArray
    boundary: set[int]
    status: str
    iterations: int = 0
    plain: int = 0
    newton: int = 0
    state: tuple[FloatArray, FloatArray, FloatArray] | None = None
    straight: bool = False
    code: int = local_global.KAPPA
    shapes: FloatArray | None = None
    #: > 0: converged at the rounding floor (``local_global.FLOOR_MERIT``) with this last step
    floor_step: float = 0.0


@dataclass(frozen=True, slots=True)
class FamilySpec:
    """A family's parameters resolved per input point."""

    name: str
    code: int
    mode: int
    shape: FloatArray  # per input point: a, or the weight (ignored for automatic weights)
    tension: FloatArray  # per input point: μ of eq. 6.8


def _per_point(name: str, value: Any, n: int, lo: float, hi: float, hi_open: bool) -> FloatArray:
    """A scalar or a length-n list of numbers in [lo, hi) (or [lo, hi]), as an (n,) array."""
    field = f"options.{name}"
    if isinstance(value, bool) or not isinstance(value, int | float | list | tuple | np.ndarray):
        raise InvalidOptionError(f'option "{name}" must be a number or a list of numbers', field=field)
    arr = np.asarray(value, dtype=object)
    if arr.ndim == 0:
        values = [value] * n
    elif arr.ndim == 1:
        if len(arr) != n:
            raise InvalidOptionError(f'option "{name}" has {len(arr)} values for {n} points', field=field)
        values = list(arr)
    else:
        raise InvalidOptionError(f'option "{name}" must be a number or a flat list', field=field)
    out = np.empty(n)
    bound = ")" if hi_open else "]"
    for i, v in enumerate(values):
        where = field if arr.ndim == 0 else f"{field}[{i}]"
        if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
            raise InvalidOptionError(f'option "{name}" must hold numbers', field=where)
        f = float(v)
        if not np.isfinite(f) or f < lo or f > hi or (hi_open and f >= hi):
            raise InvalidOptionError(f'option "{name}" values must lie in [{lo:.6g}, {hi:.6g}{bound}',
                                     field=where)  # fmt: skip
        out[i] = f
    return out


def family_spec(family: str, n: int, params: dict[str, Any]) -> FamilySpec:
    """Validate the family parameters for ``n`` input points (unknown ones are rejected)."""
    allowed = FAMILY_PARAMETERS[family]
    for key in params:
        if key not in allowed:
            raise InvalidOptionError(
                f'option "{key}" does not apply to family "{family}"; it takes {list(allowed) or "none"}',
                field=f"options.{key}",
            )
    ones = np.ones(n)
    if family == "hermite":  # solved per span by solver.hermite; its parameters are checked there
        return FamilySpec(family, local_global.KAPPA, rational.FIXED, ones, ones)
    code = FAMILY_CODES[family]
    if family in A_RANGE:
        lo, hi = A_RANGE[family]
        a = _per_point("a", params.get("a", A_DEFAULT[family]), n, lo, hi, True)
        return FamilySpec(family, code, rational.FIXED, a, ones)
    if family == "rational":
        rule = params.get("weights", "clamped")
        if isinstance(rule, str):
            if rule not in WEIGHT_RULES:
                raise InvalidOptionError(f'option "weights" must be one of {list(WEIGHT_RULES)} or a list of '
                                         "positive numbers", field="options.weights")  # fmt: skip
            mode = WEIGHT_RULES[rule]
            shape = ones.copy()
        else:
            mode = rational.FIXED
            shape = _per_point("weights", rule, n, 1e-300, MAX_WEIGHT, False)
            if np.any(shape <= 0.0):
                bad = int(np.flatnonzero(shape <= 0.0)[0])
                raise InvalidOptionError(
                    'option "weights" values must be positive', field=f"options.weights[{bad}]"
                )
        if "tension" in params and mode != rational.CLAMPED:
            raise InvalidOptionError(
                'option "tension" applies to weights "clamped" only', field="options.tension"
            )
        tension = _per_point("tension", params.get("tension", 1.0), n, 1e-6, MAX_WEIGHT, False)
        return FamilySpec(family, code, mode, shape, tension)
    return FamilySpec(family, code, rational.FIXED, ones, ones)


def fit(
    points: Any,
    closed: bool = False,
    family: str = "kappa",
    *,
    state: CurveState | dict[str, Any] | None = None,
    measure: bool = True,
    fallbacks: bool = True,
    **options: Any,
) -> Curve:
    """Fit a κ-family curve through ``points``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Input points (x, y) in order; n >= 2 open, n >= 3 closed.
    closed : bool
        Closed curve (one segment per point) or open (the first and last points are the
        ends; one segment per interior point).
    family : {"kappa", "rational", "epsilon", "epsilon-trig", "hermite"}
        Curve family. Its parameters are passed as keyword options: ``a`` (εκ-curves: one
        value or one per point, in [2/3, 1) for ``epsilon``, [1/2, 1) for ``epsilon-trig``),
        ``weights`` (rational: ``"unit"``, ``"half-angle"``, ``"min-eccentricity"``,
        ``"clamped"`` or one positive weight per point) and ``tension`` (μ of the clamped
        weights), ``tangents`` and ``curvatures`` (Hermite: per point an angle in radians of
        the direction of travel, and a curvature magnitude, or None for the κ-curve's value;
        :mod:`solver.hermite`). Per-point values of an open curve's two end points are not
        used (Hermite: must be None there).
    state : CurveState or dict, optional
        Warm start from a previous result's ``state`` (while a point is dragged). A state
        for another point count or closedness is ignored and the diagnostics say so.
    measure : bool
        False skips the diagnostics measured by dense sampling (peaks, joins, per-point
        reports stay empty; status, iterations and residuals are kept), for callers that
        refit in a loop and measure only the curve they keep. Families other than κ and the
        εκ/rational bases (Hermite, corners) always measure; rational curves with automatic
        weights find their peaks even so (their tension retry is decided on them), and a
        curve from a raised tension is measured in full.
    fallbacks : bool
        False: when Newton does not converge (warm, then cold), the curve is returned as it
        stands (status ``max-iterations``), without the least-squares and
        Levenberg–Marquardt fallback solves or a raised tension, for callers that try small
        moves of a converged curve and drop the ones that fail.
    **options
        Fields of :class:`solver.options.Options`.

    Returns
    -------
    Curve

    Raises
    ------
    InvalidPointsError
        Malformed, non-finite or too few points.
    InvalidOptionError
        Unknown family or option, bad option value, malformed state.
    DegenerateCurveError
        All points coincide, or collinear points that a κ-curve cannot pass in order.
    NonFiniteResultError
        The solve produced non-finite numbers (never returned as values).

    Examples
    --------
    >>> curve = fit([(-1, 0), (0, 1), (1, 0), (2, 1)])
    >>> curve.diagnostics.converged
    True
    >>> curve.controls[0, 1].round(5).tolist()
    [-0.08187, 1.71183]
    """
    if not isinstance(closed, bool | np.bool_):
        raise InvalidOptionError('"closed" must be a boolean', field="closed")
    closed = bool(closed)
    if family not in FAMILIES:
        if family in PLANNED_FAMILIES:
            raise InvalidOptionError(
                f'family "{family}" is not available yet; available: {list(FAMILIES)}', field="family"
            )
        raise InvalidOptionError(f'unknown family "{family}"; available: {list(FAMILIES)}', field="family")
    params = {k: options.pop(k) for k in list(options) if k in FAMILY_OPTION_NAMES}
    corners = options.pop("corners", None)
    opts = Options.from_kwargs(**options)
    pts = as_points(points, closed)
    spec = family_spec(family, len(pts), params)
    if corners is not None:
        from solver.corners import corner_indices, fit_with_corners

        sharp = corner_indices(corners, len(pts), closed)
        if sharp:
            return fit_with_corners(pts, closed, family, sharp, params, options)
    if family == "hermite":
        from solver.hermite import fit_hermite

        return fit_hermite(pts, closed, params, options, state)
    warm_note = "cold"
    # automatic weights: Newton alone first, the fallbacks after (STAGED_FALLBACKS)
    staged = STAGED_FALLBACKS and spec.mode != rational.FIXED and opts.method == "newton"
    retries = fallbacks and not staged  # the fallback solves right after a failed Newton solve
    usual = _plain(pts, closed, opts)
    if usual is not None:
        # the usual input, judged in one compiled pass: no coincident neighbours to merge and
        # not straight, so neither merge_duplicates nor _closed_form has anything to do
        frame, merged = usual
        kept_input = merged.source.copy()
        solved = None
    else:
        frame = Frame.of(pts)
        unit = frame.to_unit(pts)
        box = unit.max(axis=0) - unit.min(axis=0)
        diag = float(np.hypot(*box))
        merged = merge_duplicates(unit, closed, opts.merge_tolerance * diag)
        # the first input index of each distinct point (assigned last to first, so the first wins)
        kept_input = np.empty(len(merged.points), dtype=np.int64)
        kept_input[merged.source[::-1]] = np.arange(len(merged.source))[::-1]
        solved = _closed_form(merged.points, closed, opts, diag)
    if solved is None:
        init, warm_note = _initial_guess(merged.points, closed, frame, state)
        solved, warm_note = _warm_then_cold(merged.points, closed, opts, init, spec, kept_input, retries, warm_note)
    elif state is not None:
        warm_note = "ignored: this input has a closed-form solution"
    if spec.mode == rational.FIXED or solved.straight:
        _raise_non_finite(solved.status, spec.name)
        return _assemble(pts, closed, family, frame, merged, kept_input, solved, opts, warm_note, measure)
    # automatic weights: the retry below is decided on the peaks, which are found even when
    # the rest is not measured
    curve = _assemble(pts, closed, family, frame, merged, kept_input, solved, opts, warm_note, measure,
                      peaks=True)  # fmt: skip
    if not _weights_ok(curve) and (fallbacks or solved.status == "converged"):
        # a converged solve ran no fallbacks: the staged order changes nothing for it
        retry = _staged_retry if staged and solved.status != "converged" else _raise_tension
        curve = retry(curve, pts, closed, family, frame, merged, kept_input, opts, spec, solved.iterations)
    _raise_non_finite(curve.diagnostics.status, spec.name)
    return curve


def _warm_then_cold(
    m: FloatArray, closed: bool, opts: Options, init: tuple[FloatArray, FloatArray, FloatArray] | None,
    spec: FamilySpec, kept_input: IntArray, retries: bool, warm_note: str,
) -> tuple[_Solved, str]:  # fmt: skip
    """Stage 4 from ``init`` (a warm start, or None): the solve and the warm start's note.

    A warm start gets a bounded budget: from a state whose active set no longer fits the
    moved points it can cycle where a cold start converges, so it falls back, and no
    fallbacks: a warm start that has not converged in its budget is followed by a cold
    solve, which has them (``retries``; the dense least-squares fallback from the warm
    iterate took 1.5 s for a 40-point rational piece of a vectorize whose cold solve takes
    20 ms).
    """
    if init is None:
        return _solve_family(m, closed, opts, None, spec, kept_input, fallbacks=retries), warm_note
    budget = min(opts.max_iterations, WARM_BUDGET)
    solved = _solve_family(m, closed, replace(opts, max_iterations=budget), init, spec, kept_input, fallbacks=False)
    if solved.status == "converged":
        return solved, warm_note
    spent = solved.iterations
    solved = _solve_family(m, closed, opts, None, spec, kept_input, fallbacks=retries)
    solved.iterations += spent
    return solved, f"tried, then cold: the warm start had not converged after {spent} iterations"


def _plain(pts: FloatArray, closed: bool, opts: Options) -> tuple[Frame, Merged] | None:
    """The unit-box frame and points of the usual input, or None (see :func:`_refit_frame`)."""
    if len(pts) < 3:
        return None
    plain, cx, cy, scale = _refit_frame(pts, closed, opts.merge_tolerance, opts.collinear_tolerance)
    if not plain:
        return None
    frame = Frame(center=np.array([cx, cy]), scale=scale)
    return frame, Merged(points=frame.to_unit(pts), source=np.arange(len(pts), dtype=np.int64), dropped=[])


_REFIT_OPTIONS = Options()


@njit(cache=True)
def _finite(a: FloatArray) -> bool:
    """Whether every value of ``a`` is finite (one compiled pass: numpy's all(isfinite) cost ~4 µs)."""
    for v in a.flat:
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True)
def _within(a: FloatArray, lo: float, hi: float) -> bool:
    """Whether every value of ``a`` lies in [lo, hi] (False for NaN)."""
    for v in a.flat:
        if not lo <= v <= hi:
            return False
    return True


@njit(cache=True, error_model="numpy")
def _refit_frame(
    pts: FloatArray, closed: bool, merge: float, collinear: float
) -> tuple[bool, float, float, float]:
    """Whether :func:`refit_kappa` can solve ``pts``, and their unit-box frame (centre, scale).

    The frame is :class:`Frame`'s. Solvable: finite, no coincident neighbours (``merge``),
    not straight (``collinear``, as :func:`_closed_form` judges), so that :func:`fit` would
    neither merge them nor use its closed form.
    """
    n = pts.shape[0]
    lox = hix = pts[0, 0]
    loy = hiy = pts[0, 1]
    for i in range(n):
        x, y = pts[i, 0], pts[i, 1]
        if not (np.isfinite(x) and np.isfinite(y)):
            return False, 0.0, 0.0, 0.0
        lox, hix, loy, hiy = min(lox, x), max(hix, x), min(loy, y), max(hiy, y)
    scale = max(hix - lox, hiy - loy)
    cx, cy = 0.5 * (lox + hix), 0.5 * (loy + hiy)
    if not scale > 0.0 or scale <= 4.0 * np.finfo(np.float64).eps * max(abs(cx), abs(cy)):
        return False, cx, cy, scale
    diag = np.hypot((hix - lox) / scale, (hiy - loy) / scale)
    last = n if closed else n - 1
    mx = my = 0.0
    for i in range(n):
        mx += (pts[i, 0] - cx) / scale
        my += (pts[i, 1] - cy) / scale
    mx /= n
    my /= n
    sxx = syy = sxy = 0.0
    for i in range(n):
        ux, uy = (pts[i, 0] - cx) / scale, (pts[i, 1] - cy) / scale
        if i < last:
            j = (i + 1) % n
            if np.hypot((pts[j, 0] - cx) / scale - ux, (pts[j, 1] - cy) / scale - uy) <= merge * diag:
                return False, cx, cy, scale
        sxx += (ux - mx) * (ux - mx)
        syy += (uy - my) * (uy - my)
        sxy += (ux - mx) * (uy - my)
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    nx, ny = -np.sin(angle), np.cos(angle)
    off = 0.0
    for i in range(n):
        off = max(off, abs(((pts[i, 0] - cx) / scale - mx) * nx + ((pts[i, 1] - cy) / scale - my) * ny))
    if off <= collinear * diag:
        return False, cx, cy, scale
    return True, cx, cy, scale


#: The note of a curve's diagnostics made with ``measure=False`` (:func:`line_curve`,
#: :func:`_assemble`, :func:`_settle_kappa`).
_NOT_MEASURED = "diagnostics not measured (measure=False)"


def line_curve(points: FloatArray) -> Curve:
    """``fit(points, measure=False)`` for two points (an open line), without fit's generic stages.

    The same Curve, number for number (a test compares them): the control points go through
    the unit box and back as fit's do; on a line through its two points every residual and
    interpolation error is exactly zero. For callers that fit many corner-to-corner lines
    (:mod:`solver.raster.fit`; fit's validation, merging and assembly cost ~90 µs per line).
    Raises :class:`DegenerateCurveError` when the points coincide, as fit does.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    frame = Frame.of(pts)
    m = frame.to_unit(pts)
    unit_ctrl = np.array([[m[0], 0.5 * (m[0] + m[1]), m[1]]])
    ctrl = frame.from_unit(unit_ctrl)
    if not _finite(ctrl):
        raise NonFiniteResultError("the curve has non-finite control points", field="points")
    seg, t = np.zeros(2, dtype=np.int64), np.array([0.0, 1.0])
    # the residual and the errors as fit's assembly measures them (rounding included)
    on = SegmentSet(unit_ctrl, None, None).evaluate(seg, t)
    residuals = {"interpolation": float(np.max(np.hypot(*(on - m).T))), "vertex": 0.0, "curvature": 0.0}
    err = float(np.hypot(*(SegmentSet(ctrl, None, None).evaluate(seg, t) - frame.from_unit(m)).T).max())
    diag = frame.scale * float(np.hypot(*(m.max(axis=0) - m.min(axis=0))))
    diagnostics = Diagnostics(
        converged=True, status="converged", iterations=0, plain_iterations=0, newton_iterations=0,
        residuals=residuals, max_interpolation_error=err,
        max_interpolation_error_relative=err / diag if diag > 0 else 0.0, max_g1_angle=0.0,
        max_curvature_mismatch=0.0, inflections=[], straight_joins=[], boundary_points=[], peaks=[],
        off_point_peaks=[], joins=[], points=[], merged=[], warm_start="cold", straight=True,
        notes=[_NOT_MEASURED, LINE_NOTE],
    )  # fmt: skip
    return Curve(ctrl, ("line",), False, "kappa", pts, seg, t, diagnostics, None)


def refit_kappa(
    points: FloatArray, closed: bool, state: CurveState | None
) -> tuple[FloatArray, CurveState, int] | None:
    """Control points (m, 3, 2), state and solver steps of the κ-curve through ``points``, warm from ``state``.

    The fast path for callers that refit point sets in a loop (the raster fit and polish,
    :mod:`solver.raster.fit`): the same normalisation and solve as :func:`fit` with default
    options (the same numbers, bit for bit), without its validation, merging and
    diagnostics; ``state`` is trusted to be one this function or :func:`fit` returned.
    ``state`` None is a cold start; a warm start that does not converge within
    :data:`WARM_BUDGET` iterations falls back to a cold one, as in :func:`fit`; the steps
    count both, as fit's ``diagnostics.iterations`` does. Returns
    None, for the caller to use :func:`fit`, when the points are too few or not finite, are
    straight or have coincident neighbours, the state does not match them, or the solve
    does not converge.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    n = len(pts)
    if pts.ndim != 2 or n < 3 or pts.shape[1] != 2:  # two points: fit's closed-form line
        return None
    opts = _REFIT_OPTIONS
    k = n if closed else n - 2
    if state is not None:
        if (
            state.closed != closed
            or not len(state.controls) == len(state.ratios) == len(state.parameters) == k
        ):
            return None  # (the compiled solve reads k of each unchecked)
        c0 = np.ascontiguousarray(state.controls, dtype=np.float64)
        l0 = np.ascontiguousarray(state.ratios, dtype=np.float64)
        t0 = np.ascontiguousarray(state.parameters, dtype=np.float64)
    else:
        c0, l0, t0 = _NO_STATE
    ok, ctrl, c, lam, t, steps = _refit_solve(
        pts, closed, state is not None, c0, l0, t0, opts.merge_tolerance, opts.collinear_tolerance,
        opts.warmup, opts.switch, opts.newton_attempt, opts.halvings, opts.tolerance,
        opts.residual_tolerance, opts.max_iterations, WARM_BUDGET,
    )  # fmt: skip
    if not ok:
        return None
    return ctrl, CurveState(closed=closed, controls=c, ratios=lam, parameters=t), steps


_NO_STATE = (np.zeros((0, 2)), np.zeros(0), np.zeros(0))


@dataclass(frozen=True, slots=True)
class Refit:
    """A curve from :func:`refit_family`: fit's segments (input coordinates), state and steps."""

    controls: FloatArray
    basis: int | None
    shapes: FloatArray | None
    state: CurveState
    steps: int


#: :func:`refit_family`'s options per ``max_iterations`` (frozen, validated once each).
_SHAPED_OPTIONS: dict[int, Options] = {}


def refit_family(
    points: FloatArray, closed: bool, family: str, params: dict[str, Any], state: CurveState | None,
    max_iterations: int | None = None, fallbacks: bool = True,
) -> Refit | Curve | None:  # fmt: skip
    """:func:`refit_kappa` for the εκ families (``epsilon``, ``epsilon-trig``: a shape ``a`` per point).

    ``fit(points, closed, family, state=state, measure=False, fallbacks=fallbacks,
    max_iterations=max_iterations, **params)``, number for number, without its validation of
    the points (a test compares them): a converged curve as a :class:`Refit` (its segments,
    state and steps, without fit's diagnostics); any other outcome of the solve (not
    converged after the fallbacks asked for, a point at a minimum of |κ|) as fit's own
    :class:`Curve`, assembled as fit assembles it. Returns None, for the caller to use
    :func:`fit`, before any solve where fit would do more: another family, too few or not
    plain points (as refit_kappa). ``params`` are checked as fit checks them.
    """
    if family not in A_RANGE:
        return None
    pts = np.ascontiguousarray(points, dtype=np.float64)
    n = len(pts)
    if pts.ndim != 2 or n < 3 or pts.shape[1] != 2:
        return None
    spec = family_spec(family, n, params)
    key = int(max_iterations) if max_iterations is not None else _REFIT_OPTIONS.max_iterations
    opts = _SHAPED_OPTIONS.get(key)
    if opts is None:
        opts = _SHAPED_OPTIONS.setdefault(key, Options.from_kwargs(max_iterations=key))
    usual = _plain(pts, closed, opts)
    if usual is None:
        return None
    frame, merged = usual
    unit, every = merged.points, merged.source
    init, note = _initial_guess(unit, closed, frame, state)
    solved, note = _warm_then_cold(unit, closed, opts, init, spec, every, fallbacks, note)
    unit_ctrl, _, basis, shapes = _output_segments(solved, solved.controls)
    ctrl = frame.from_unit(unit_ctrl)
    if (
        solved.status != "converged" or solved.state is None or not _finite(ctrl)
        or _vertex_residual(solved, SegmentSet(unit_ctrl, basis, shapes if basis is not None else None), unit,
                            closed) > VERTEX_SLACK
    ):  # fmt: skip
        # what fit does after its solve (a fixed-shape family): the curve with its status
        _raise_non_finite(solved.status, spec.name)
        return _assemble(pts, closed, family, frame, merged, every, solved, opts, note, measure=False)
    c, lam, t = solved.state
    return Refit(ctrl, basis, shapes,
                 CurveState(closed=closed, controls=frame.from_unit(c), ratios=lam.copy(), parameters=t.copy()),
                 solved.iterations)  # fmt: skip


def settle_refit(
    points: FloatArray, closed: bool, state: CurveState, family: str = "kappa", params: dict[str, Any] | None = None
) -> Curve:  # fmt: skip
    """The :class:`Curve` (``measure=False``) of a curve :func:`refit_kappa` or :func:`refit_family` solved.

    ``state`` is the state the refit returned for these points (with ``family`` and
    ``params`` as given to it): converged, so the curve is assembled from it as it stands
    (fit's assembly: residuals, joins, interpolation errors), without fit's validation and
    without its warm solve, which from a converged state only repeats the solve's last
    evaluation (and may move the unknowns by rounding: the curve returned is then exactly
    the one the caller measured). The diagnostics count no iterations (the caller counted
    the refit's) and say the start was warm. For callers that keep many refitted pieces
    (:mod:`solver.raster.fit`: a page of glyphs settles thousands). Points the refits would
    not solve (too few, straight, coincident neighbours) go through :func:`fit`.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    opts = _REFIT_OPTIONS
    k = len(pts) if closed else len(pts) - 2
    if family == "kappa" and not params and len(pts) >= 3 and state.closed == closed and len(state.controls) == k:
        quick = _settle_kappa(pts, closed, state, opts)
        if quick is not None:
            return quick
    usual = _plain(pts, closed, opts)
    if usual is None or state.closed != closed or len(state.controls) != k or (family != "kappa" and family not in A_RANGE):
        return fit(pts, closed=closed, family=family, measure=False, state=state, **(params or {}))
    spec = family_spec(family, len(pts), params or {})
    frame, merged = usual
    unit, every = merged.points, merged.source
    c = frame.to_unit(np.asarray(state.controls, dtype=np.float64))
    lam = np.asarray(state.ratios, dtype=np.float64).copy()
    t = np.asarray(state.parameters, dtype=np.float64).copy()
    ctrl = quadratic_controls(unit, closed, c, lam)
    off = 0 if closed else 1
    if closed:
        seg, tt = np.arange(k), t.copy()
    else:
        seg, tt = np.concatenate([[0], np.arange(k), [k - 1]]), np.concatenate([[0.0], t, [1.0]])
    boundary = {int(j + off) for j in np.flatnonzero((t <= 0.0) | (t >= 1.0))}
    solved = _Solved(ctrl, ("quadratic",) * k, seg, tt, boundary, "converged", state=(c, lam, t),
                     code=spec.code, shapes=spec.shape[off : off + k].copy())  # fmt: skip
    return _assemble(pts, closed, family, frame, merged, every, solved, opts, "used", measure=False)


def _settle_kappa(pts: FloatArray, closed: bool, state: CurveState, opts: Options) -> Curve | None:
    """:func:`settle_refit` of a κ state in one compiled pass (:func:`_settle_kernel`), or None.

    The Curve :func:`_assemble` makes of it with ``measure=False``, value for value (a test
    compares every field): its per-call numpy steps cost ~0.3 ms a piece, and a traced
    outline settles one piece per corner (sk_horse: 20). None where the kernel does not
    apply (points :func:`refit_kappa` would not solve, non-finite controls): the caller's
    general path answers then.
    """
    c_in = np.ascontiguousarray(state.controls, dtype=np.float64)
    lam = np.ascontiguousarray(state.ratios, dtype=np.float64)
    t = np.ascontiguousarray(state.parameters, dtype=np.float64)
    got = _settle_kernel(pts, closed, c_in, lam, t, opts.merge_tolerance, opts.collinear_tolerance, FLAT_CURVATURE)
    ok, ctrl, c_out, seg, tt, interp, vertex, mismatch, max_err, diag = got
    if not ok:
        return None
    k = len(c_out)
    status = "converged"
    notes = [_NOT_MEASURED]
    if vertex > VERTEX_SLACK:
        status = "curvature-minimum"
        notes.append("some points sit at a minimum of |κ| on their segment (see points[].local_max)")
    off = 0 if closed else 1
    boundary = sorted(int(j + off) for j in np.flatnonzero((t <= 0.0) | (t >= 1.0)))
    diagnostics = Diagnostics(
        converged=status == "converged", status=status, iterations=0, plain_iterations=0, newton_iterations=0,
        residuals={"interpolation": interp, "vertex": vertex, "curvature": mismatch}, max_interpolation_error=max_err,
        max_interpolation_error_relative=max_err / diag if diag > 0 else 0.0, max_g1_angle=0.0,
        max_curvature_mismatch=0.0, inflections=[], straight_joins=[], boundary_points=boundary, peaks=[],
        off_point_peaks=[], joins=[], points=[], merged=[], warm_start="used", straight=False, notes=notes,
    )  # fmt: skip
    curve_state = CurveState(closed=closed, controls=c_out, ratios=lam.copy(), parameters=t.copy())
    return Curve(ctrl, ("quadratic",) * k, closed, "kappa", pts, seg, tt, diagnostics, curve_state, None, None)


@njit(cache=True, error_model="numpy")
def _settle_kernel(
    pts: FloatArray, closed: bool, c_in: FloatArray, lam: FloatArray, t: FloatArray, merge: float, collinear: float,
    flat: float,
) -> tuple[bool, FloatArray, FloatArray, IntArray, FloatArray, float, float, float, float, float]:  # fmt: skip
    """:func:`_settle_kappa`'s numbers: the frame, controls and measures of :func:`_assemble` (same operations).

    Returns ok, controls (input coordinates), c through the frame and back (the state's),
    each point's segment and parameter, the residuals (interpolation, vertex, curvature:
    unit box), the largest interpolation error (input units) and the unit box's diagonal in
    input units.
    """
    n = pts.shape[0]
    k = c_in.shape[0]
    empty = np.zeros((0, 3, 2))
    ok, cx, cy, scale = _refit_frame(pts, closed, merge, collinear)
    if not ok:
        return False, empty, np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros(0), 0.0, 0.0, 0.0, 0.0, 0.0
    unit = np.empty((n, 2))
    for i in range(n):
        unit[i, 0] = (pts[i, 0] - cx) / scale
        unit[i, 1] = (pts[i, 1] - cy) / scale
    c = np.empty((k, 2))
    for i in range(k):
        c[i, 0] = (c_in[i, 0] - cx) / scale
        c[i, 1] = (c_in[i, 1] - cy) / scale
    unit_ctrl = quadratic_controls(unit, closed, c, lam)
    ctrl = np.empty_like(unit_ctrl)
    for i in range(k):
        for j in range(3):
            ctrl[i, j, 0] = unit_ctrl[i, j, 0] * scale + cx
            ctrl[i, j, 1] = unit_ctrl[i, j, 1] * scale + cy
    if not _finite(ctrl):
        return False, empty, np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros(0), 0.0, 0.0, 0.0, 0.0, 0.0
    c_out = np.empty((k, 2))
    for i in range(k):
        c_out[i, 0] = c[i, 0] * scale + cx
        c_out[i, 1] = c[i, 1] * scale + cy
    # joins (input coordinates): the worst relative |κ| mismatch of the curved ones
    count = k if closed else k - 1
    _, _, _, mm, _, straight = _poly_joins(ctrl, max(count, 0), flat / scale)
    mismatch = 0.0
    for j in range(mm.shape[0]):
        if not straight[j]:
            mismatch = max(mismatch, mm[j])
    off = 0 if closed else 1
    seg = np.empty(n, np.int64)
    tt = np.empty(n)
    for i in range(k):
        seg[i + off] = i
        tt[i + off] = t[i]
    if not closed:
        seg[0], tt[0] = 0, 0.0
        seg[n - 1], tt[n - 1] = k - 1, 1.0
    on = poly_derivatives(unit_ctrl, seg, tt)
    on_in = poly_derivatives(ctrl, seg, tt)
    interp = 0.0
    max_err = 0.0
    lox, hix, loy, hiy = unit[0, 0], unit[0, 0], unit[0, 1], unit[0, 1]
    for i in range(n):
        interp = max(interp, np.hypot(on[i, 0, 0] - unit[i, 0], on[i, 0, 1] - unit[i, 1]))
        dx = on_in[i, 0, 0] - (unit[i, 0] * scale + cx)
        dy = on_in[i, 0, 1] - (unit[i, 1] * scale + cy)
        max_err = max(max_err, np.hypot(dx, dy))
        lox, hix = min(lox, unit[i, 0]), max(hix, unit[i, 0])
        loy, hiy = min(loy, unit[i, 1]), max(hiy, unit[i, 1])
    miss = local_global.vertex_misses(local_global.KAPPA, unit_ctrl, t.copy(), unit[off : off + k].copy(), np.ones(k))
    vertex = 0.0
    for j in range(k):
        vertex = max(vertex, miss[j])
    diag = scale * np.hypot(hix - lox, hiy - loy)
    return True, ctrl, c_out, seg, tt, interp, vertex, mismatch, max_err, diag


@njit(cache=True, error_model="numpy")
def _refit_solve(
    pts: FloatArray, closed: bool, warm: bool, c_state: FloatArray, l_state: FloatArray, t_state: FloatArray,
    merge: float, collinear: float, warmup: int, switch: float, attempt: int, halvings: int, tol: float,
    res_tol: float, max_iter: int, warm_budget: int,
) -> tuple[bool, FloatArray, FloatArray, FloatArray, FloatArray, int]:  # fmt: skip
    """:func:`refit_kappa`'s work in one compiled call: frame, warm then cold solve, controls.

    The same operations as :func:`fit`'s normalisation and solve, in the same order (the
    same numbers bit for bit); ``warm`` says whether ``c_state``/``l_state``/``t_state``
    (input coordinates) are a start. Returns (ok, controls, c, λ, t, steps), c in input
    coordinates, steps the plain and Newton steps of the warm and cold solves together.
    """
    n = pts.shape[0]
    ok, cx, cy, scale = _refit_frame(pts, closed, merge, collinear)
    if not ok:
        return False, np.zeros((0, 3, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0), 0
    unit = np.empty((n, 2))
    for i in range(n):
        unit[i, 0] = (pts[i, 0] - cx) / scale
        unit[i, 1] = (pts[i, 1] - cy) / scale
    k = n if closed else n - 2
    ones = np.ones(k)
    status = -1
    steps = 0
    c = np.empty((k, 2))
    lam = np.empty(k)
    t = np.empty(k)
    if warm:
        for j in range(k):
            c[j, 0] = (c_state[j, 0] - cx) / scale
            c[j, 1] = (c_state[j, 1] - cy) / scale
            v = l_state[j]
            if closed:
                if v >= 1.0:
                    v = 1.0 - 1e-6
            elif j == k - 1:
                v = 1.0
            elif v > 1.0 - 1e-6:
                v = 1.0 - 1e-6
            if v < 1e-6:
                v = 1e-6
            lam[j] = v
            t[j] = t_state[j]
        status, spent = local_global.solve(
            local_global.KAPPA, rational.FIXED, ones, ones, unit, closed, c, lam, t, runtime_int(0), np.inf,
            attempt, halvings, runtime_bool(True), tol, res_tol, min(max_iter, warm_budget), 0.0,
        )[:2]  # fmt: skip
        steps += spent
    if status != local_global.CONVERGED:
        off = 0 if closed else 1
        for j in range(k):
            c[j, 0] = unit[j + off, 0]
            c[j, 1] = unit[j + off, 1]
            lam[j] = 0.5
            t[j] = 0.5
        if not closed:
            lam[k - 1] = 1.0
        status, spent = local_global.solve(
            local_global.KAPPA, rational.FIXED, ones, ones, unit, closed, c, lam, t, warmup, switch,
            attempt, halvings, runtime_bool(True), tol, res_tol, max_iter, 0.0,
        )[:2]  # fmt: skip
        steps += spent
    if status != local_global.CONVERGED or not (_finite(c) and _finite(lam)):
        return False, np.zeros((0, 3, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0), steps
    ctrl = quadratic_controls(unit, closed, c, lam)
    for s in range(ctrl.shape[0]):
        for q in range(3):
            ctrl[s, q, 0] = ctrl[s, q, 0] * scale + cx
            ctrl[s, q, 1] = ctrl[s, q, 1] * scale + cy
    out = np.empty((k, 2))
    for j in range(k):
        out[j, 0] = c[j, 0] * scale + cx
        out[j, 1] = c[j, 1] * scale + cy
    return True, ctrl, out, lam, t, steps


def kappa_sensitivity(
    points: FloatArray, closed: bool, state: CurveState, which: IntArray, dirs: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """Derivatives of a converged κ-curve's middles c, join ratios λ and parameters t by moves of its points.

    Move j shifts input point ``which[j]`` along ``dirs[j]`` (per unit of length in the
    points' coordinates); ``state`` is the converged solution through ``points``, as
    :func:`refit_kappa` or :func:`fit` (default options) return it. Returns dc (q, n, 2),
    dλ (q, n) and dt (q, n) (0 for a point held at a bound of t), n the unknowns of
    ``state``, from one factorisation of the Newton matrix at
    the solution (:func:`solver.local_global.point_sensitivity`), or None when it is
    singular or a moved point is an open curve's end (those are not unknowns' points).
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(state.controls)
    off = 0 if closed else 1
    k = np.asarray(which, dtype=np.int64) - off
    if len(pts) != n + 2 * off or np.any(k < 0) or np.any(k >= n):
        return None
    frame = Frame.of(pts)
    unit = frame.to_unit(pts)
    ok, dc, dl, dt = local_global.point_sensitivity(
        local_global.KAPPA, rational.FIXED, np.ones(n), np.ones(n), unit, closed,
        frame.to_unit(state.controls), np.asarray(state.ratios, dtype=np.float64).copy(),
        np.asarray(state.parameters, dtype=np.float64).copy(), k, np.ascontiguousarray(dirs, dtype=np.float64),
    )  # fmt: skip
    if not ok:
        return None
    # a move of 1 in the points' units is 1/scale in the unit box: c scales back, λ and t do not
    return dc, dl / frame.scale, dt / frame.scale


def _raise_non_finite(status: str, name: str) -> None:
    if status == "non-finite":
        raise NonFiniteResultError(f"the {name} solve produced non-finite numbers", field="points")


def _weights_ok(curve: Curve) -> bool:
    """Converged, with every |κ| maximum at an input point."""
    return curve.diagnostics.converged and not curve.diagnostics.off_point_peaks


def _raise_tension(
    curve: Curve, pts: FloatArray, closed: bool, family: str, frame: Frame, merged: Merged,
    kept_input: IntArray, opts: Options, spec: FamilySpec, spent: int,
) -> Curve:  # fmt: skip
    """Refit with the tension μ of an automatic weight rule raised at every point.

    Every rule gives a circle's weight on an isosceles polygon, the weight at which the
    segment's |κ| is constant, so a weight just below it turns the vertex condition's
    maximum into a minimum (§6.3; a segment spanning the minor vertex of its ellipse). A
    rule's curve can therefore sit at that edge and have no solution with its maxima at the
    points: the dissertation minimises the weight energy E_w (eq. 6.18) as a soft term for
    this reason. Here the conditions stay exact and the weights move off the rule by one
    factor, the smallest of :data:`TENSION_STEPS` that gives a converged curve with its
    maxima at the points (on the seeded random stars of the tests, 1.1 always did). The
    factor is reported in ``diagnostics.tension_scale`` and a note; the first curve is
    returned unchanged when no factor helps, unless it broke down numerically (which fit
    would answer with an error): then the first finite retry is returned, unconverged,
    with its factor, a note, and every attempt's iterations.
    """
    d0 = curve.diagnostics
    why = "did not converge" if not d0.converged else "left |κ| maxima off the input points"
    if d0.status == "non-finite":
        why = "broke down numerically"
    raised, finite, spent = _tension_ladder(pts, closed, family, frame, merged, kept_input, opts, spec, spent,
                                            why, True)  # fmt: skip
    if raised is not None:
        return raised
    note = (f"with the rule's weights the solve {why}; raising the tension up to {TENSION_STEPS[-1]:g}x "
            "did not help")  # fmt: skip
    if d0.status == "non-finite" and finite is not None:
        # an unconverged curve, reported as such, rather than no curve at all
        retry, factor = finite
        retry = replace(retry, diagnostics=replace(retry.diagnostics, iterations=spent))
        return _with_tension(retry, factor, f"{note}; the curve at {factor:g}x is returned unconverged")
    return _with_tension(curve, 1.0, note)


def _staged_retry(
    curve: Curve, pts: FloatArray, closed: bool, family: str, frame: Frame, merged: Merged,
    kept_input: IntArray, opts: Options, spec: FamilySpec, spent: int,
) -> Curve:  # fmt: skip
    """:func:`_raise_tension` for a rule's own weights whose Newton solve did not converge.

    That solve ran without fallbacks: Newton alone on the raised tensions comes first, and only
    if none gives the curve, the rule's own weights again with the fallbacks, then the raised
    tensions with them (:data:`STAGED_FALLBACKS`).
    """
    quick, _, spent = _tension_ladder(pts, closed, family, frame, merged, kept_input, opts, spec, spent,
                                      "did not converge (Newton)", False)  # fmt: skip
    if quick is not None:
        return quick
    solved = _solve_family(merged.points, closed, opts, None, spec, kept_input)
    solved.iterations += spent
    warm_note = curve.diagnostics.warm_start
    curve = _assemble(pts, closed, family, frame, merged, kept_input, solved, opts, warm_note, True)
    if _weights_ok(curve):
        return curve
    return _raise_tension(
        curve, pts, closed, family, frame, merged, kept_input, opts, spec, solved.iterations
    )


def _tension_ladder(
    pts: FloatArray, closed: bool, family: str, frame: Frame, merged: Merged, kept_input: IntArray,
    opts: Options, spec: FamilySpec, spent: int, why: str, fallbacks: bool,
) -> tuple[Curve | None, tuple[Curve, float] | None, int]:  # fmt: skip
    """Cold solves at each tension of :data:`TENSION_STEPS` until one gives the curve.

    Returns that curve (with its factor and a note saying the rule's own weights' solve
    ``why``) or None, the first finite retry and its factor (None if every one broke down),
    and the iterations spent in all, ``spent`` included.
    """
    finite: tuple[Curve, float] | None = None
    for factor in TENSION_STEPS:
        raised = replace(spec, tension=spec.tension * factor)
        solved = _solve_family(merged.points, closed, opts, None, raised, kept_input, fallbacks=fallbacks)
        spent += solved.iterations
        solved.iterations = spent
        retry = _assemble(pts, closed, family, frame, merged, kept_input, solved, opts, "cold", True)
        if _weights_ok(retry):
            note = (f"the weights' tension was raised to {factor:g}x at every point: with the rule's own "
                    f"weights the solve {why} (the weights sit at their circle value there, where a "
                    "maximum of |κ| can turn into a minimum)")  # fmt: skip
            return _with_tension(retry, factor, note), finite, spent
        if finite is None and retry.diagnostics.status != "non-finite":
            finite = (retry, factor)
    return None, finite, spent


def _with_tension(curve: Curve, factor: float, note: str) -> Curve:
    d = replace(curve.diagnostics, tension_scale=factor, notes=[*curve.diagnostics.notes, note])
    return replace(curve, diagnostics=d)


def _closed_form(m: FloatArray, closed: bool, opts: Options, diag: float) -> _Solved | None:
    """Lines and straight inputs, which have no curvature to place; None for everything else."""
    if not closed and len(m) == 2:
        ctrl = np.array([[m[0], 0.5 * (m[0] + m[1]), m[1]]])
        return _Solved(ctrl, ("line",), np.array([0, 0]), np.array([0.0, 1.0]), set(), "converged",
                       straight=True)  # fmt: skip
    centered = m - m.mean(axis=0)
    # the best line's direction: the major axis of the 2x2 scatter matrix, in closed form
    sxx, syy, sxy = float(centered[:, 0] @ centered[:, 0]), float(centered[:, 1] @ centered[:, 1]), \
        float(centered[:, 0] @ centered[:, 1])  # fmt: skip
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    major = np.array([np.cos(angle), np.sin(angle)])
    off_line = np.abs(centered @ np.array([-major[1], major[0]]))
    if float(off_line.max()) > opts.collinear_tolerance * diag:
        return None
    if closed:
        raise DegenerateCurveError(
            'all "points" are collinear: a closed curve through them would fold back on itself',
            indices=range(len(m)),
        )
    along = centered @ major
    steps = np.diff(along)
    if not (np.all(steps > 0) or np.all(steps < 0)):
        bad = int(np.flatnonzero(np.sign(steps[1:]) != np.sign(steps[:-1]))[0]) + 1
        raise DegenerateCurveError(
            f'"points" are collinear and reverse direction at index {bad}: a κ-curve would need a cusp there',
            indices=[bad],
        )
    n = len(m) - 2
    q = np.empty((n + 1, 2))
    q[0] = m[0]
    q[n] = m[-1]
    q[1:n] = 0.5 * (m[1:n] + m[2 : n + 1])
    ctrl = np.stack([q[:-1], 0.5 * (q[:-1] + q[1:]), q[1:]], axis=1)
    t = np.hypot(*(m[1:-1] - q[:-1]).T) / np.hypot(*(q[1:] - q[:-1]).T)
    seg = np.concatenate([[0], np.arange(n), [n - 1]])
    tt = np.concatenate([[0.0], t, [1.0]])
    return _Solved(ctrl, ("quadratic",) * n, seg, tt, set(), "converged", straight=True)


def _initial_guess(
    m: FloatArray, closed: bool, frame: Frame, state: CurveState | dict[str, Any] | None
) -> tuple[tuple[FloatArray, FloatArray, FloatArray] | None, str]:
    """Warm-start unknowns in unit-box coordinates from ``state``, or None for a cold start."""
    if state is None:
        return None, "cold"
    if isinstance(state, dict):
        try:
            state = CurveState.from_json(state)
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidOptionError(f'"state" is malformed: {exc}', field="state") from exc
    n = len(m) if closed else len(m) - 2
    if state.closed != closed:
        return None, "ignored: the state is for a curve of the other closedness"
    if not (len(state.controls) == len(state.ratios) == len(state.parameters)):
        raise InvalidOptionError('"state" arrays must have equal lengths', field="state")
    if len(state.controls) != n:
        return None, f"ignored: the state has {len(state.controls)} unknowns, this input needs {n}"
    arrays = {
        "state.controls": state.controls,
        "state.ratios": state.ratios,
        "state.parameters": state.parameters,
    }
    for name, arr in arrays.items():
        if not _finite(np.ascontiguousarray(arr, dtype=np.float64)):
            raise InvalidOptionError(f'"{name}" must be finite', field=name)
    if not _within(np.ascontiguousarray(state.ratios, dtype=np.float64), 0.0, 1.0):
        # 0 is what a converged solve reports for a join at a vanishing segment end
        raise InvalidOptionError('"state.ratios" must lie in [0, 1]', field="state.ratios")
    if not _within(np.ascontiguousarray(state.parameters, dtype=np.float64), 0.0, 1.0):
        raise InvalidOptionError('"state.parameters" must lie in [0, 1]', field="state.parameters")
    c = frame.to_unit(state.controls)
    lam = state.ratios.copy()
    if not closed:
        lam[-1] = 1.0
    lam = (
        np.where(lam >= 1.0, 1.0 - 1e-6, lam)
        if closed
        else np.concatenate([np.minimum(lam[:-1], 1.0 - 1e-6), lam[-1:]])
    )
    lam = np.maximum(lam, 1e-6)
    return (c.copy(), lam, state.parameters.copy()), "used"


def _solve_family(
    m: FloatArray,
    closed: bool,
    opts: Options,
    init: tuple[FloatArray, FloatArray, FloatArray] | None,
    spec: FamilySpec,
    kept_input: IntArray,
    fallbacks: bool = True,
) -> _Solved:
    """Stage 4: unknowns (c, λ, t) of any three-point family through the shared skeleton.

    ``fallbacks`` False skips the least-squares and Levenberg–Marquardt retries of a solve
    that Newton did not converge (for a warm start, which is followed by a cold solve).
    """
    n = len(m) if closed else len(m) - 2
    off = 0 if closed else 1
    shape = spec.shape[kept_input][off : off + n].copy()
    mu = spec.tension[kept_input][off : off + n].copy()
    if init is None:
        c = (m if closed else m[1:-1]).copy()
        lam = np.full(n, 0.5)
        t = np.full(n, 0.5)
        if not closed:
            lam[-1] = 1.0
        warmup, switch = opts.warmup, opts.switch
    else:
        c, lam, t = init
        warmup, switch = 0, np.inf
    start = (c.copy(), lam.copy(), t.copy(), shape.copy())
    status, iters, plain, newton, last, _ = local_global.solve(
        spec.code, spec.mode, shape, mu, m, closed, c, lam, t,
        warmup, switch, opts.newton_attempt, opts.halvings,
        opts.method == "newton", opts.tolerance, opts.residual_tolerance, opts.max_iterations, 0.0,
    )  # fmt: skip
    retry = fallbacks and opts.method == "newton"
    if status != local_global.CONVERGED and spec.code != local_global.KAPPA and retry:
        # bases that allow curvature minima inside a segment (weights below 1, the trig basis
        # at small a) leave the active set on t without a consistent Newton path: bounded least
        # squares on the complementarity form finds the solution from where Newton stopped
        # (from the start if Newton left non-finite numbers)
        if not (_finite(c) and _finite(lam) and _finite(t)):
            for x, x0 in zip((c, lam, t), start, strict=False):
                x[...] = x0
        status, extra = _least_squares_fallback(spec.code, spec.mode, shape, mu, m, closed, c, lam, t, opts)
        iters += extra
        last = 0.0
    if status != local_global.CONVERGED and spec.mode != rational.FIXED and retry:
        # automatic weights can make the solution set a manifold (co-circular input): retry
        # with Levenberg–Marquardt steps, which converge to it where Newton's J is singular
        c, lam, t, shape = (x.copy() for x in start)
        status, iters2, plain2, newton2, last, _ = local_global.solve(
            spec.code, spec.mode, shape, mu, m, closed, c, lam, t,
            warmup, switch, opts.newton_attempt, opts.halvings,
            True, opts.tolerance, opts.residual_tolerance, opts.max_iterations, 1.0,
        )  # fmt: skip
        iters, plain, newton = iters + iters2, plain + plain2, newton + newton2
    if not (_finite(c) and _finite(lam) and _finite(t)):
        # the start is returned, finite, as a failed solve: fit raises unless a retry helps
        c, lam, t, shape = (x.copy() for x in start)
        status = local_global.NON_FINITE
    ctrl = quadratic_controls(m, closed, c, lam)
    if spec.mode != rational.FIXED:
        for k in range(n):  # the weights of the returned segments, from their rule
            q0, ck, q2 = ctrl[k]
            shape[k] = rational.weight(spec.mode, mu[k], *(q0 - ck), *(q2 - ck))[0]
    if closed:
        seg = np.arange(n)
        tt = t.copy()
    else:
        seg = np.concatenate([[0], np.arange(n), [n - 1]])
        tt = np.concatenate([[0.0], t, [1.0]])
    off = 0 if closed else 1
    boundary = {int(k + off) for k in np.flatnonzero((t <= 0.0) | (t >= 1.0))}
    floor = float(last) if status == local_global.CONVERGED and last >= opts.tolerance else 0.0
    return _Solved(ctrl, ("quadratic",) * n, seg, tt, boundary, _STATUS[int(status)],
                   int(iters), int(plain), int(newton), (c, lam, t), code=spec.code, shapes=shape,
                   floor_step=floor)  # fmt: skip


def _least_squares_fallback(
    code: int, mode: int, shape: FloatArray, mu: FloatArray, m: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray, opts: Options,
) -> tuple[int, int]:  # fmt: skip
    """Bounded least squares on all conditions, then a Newton polish.

    This is [YAN21] §6.5 (the energy of eq. 6.22) with the weights substituted and the vertex
    rows in complementarity form (:func:`solver.local_global.dense_system`).

    Updates (c, λ, t) in place when it finds a solution; returns the status and the work done.
    """
    from scipy.optimize import least_squares
    from scipy.sparse import csr_matrix

    n = len(c)
    vs, js = local_global.row_scales(code, mode, shape, mu, m, closed, c, lam, t)

    def unpack(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        X = x.reshape(n, 4)
        return np.ascontiguousarray(X[:, :2]), np.ascontiguousarray(X[:, 2]), np.ascontiguousarray(X[:, 3])

    def fun(x: FloatArray) -> FloatArray:
        f: FloatArray = local_global.dense_system(code, mode, shape, mu, m, closed, *unpack(x), vs, js)[0]
        return f

    large = n > DENSE_LSQ_POINTS

    def jac(x: FloatArray) -> Any:
        j = local_global.dense_system(code, mode, shape, mu, m, closed, *unpack(x), vs, js)[1]
        return csr_matrix(j) if large else j

    lo = np.tile([-np.inf, -np.inf, 1e-12, 0.0], n)
    hi = np.tile([np.inf, np.inf, 1.0 - 1e-12, 1.0], n)
    if not closed:
        lo[4 * (n - 1) + 2], hi[4 * (n - 1) + 2] = 1.0 - 1e-12, 1.0
    x0 = np.column_stack([c, np.clip(lam, lo[2::4], hi[2::4]), np.clip(t, 0.0, 1.0)]).ravel()
    sol = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=200, tr_solver="lsmr" if large else "exact")  # fmt: skip
    c1, l1, t1 = unpack(sol.x)
    status, iters, *_ = local_global.solve(
        code, mode, shape, mu, m, closed, c1, l1, t1, 0, np.inf, opts.newton_attempt, opts.halvings, True,
        opts.tolerance, opts.residual_tolerance, min(opts.max_iterations, 500), 1.0,
    )  # fmt: skip
    if status == local_global.CONVERGED:
        c[:], lam[:], t[:] = c1, l1, t1
    return int(status), int(sol.nfev) + int(iters)


@njit(cache=True, error_model="numpy")
def quadratic_controls(m: FloatArray, closed: bool, c: FloatArray, lam: FloatArray) -> FloatArray:
    """Segments (Q_{k,0}, c_k, Q_{k,2}) from middles and join ratios (eq. 5.4), shape (n, 3, 2).

    Q_{k,2} = (1 − λ_k) c_k + λ_k c_{k+1} = Q_{k+1,0}; an open curve starts at m[0] and ends
    at m[-1] (c_{−1} = P_0, c_n = P_{n+1}).
    """
    n = c.shape[0]
    ctrl = np.empty((n, 3, 2))
    for k in range(n):
        if k + 1 < n:
            nxt = k + 1
            for d in range(2):
                ctrl[k, 2, d] = (1.0 - lam[k]) * c[k, d] + lam[k] * c[nxt, d]
        elif closed:
            for d in range(2):
                ctrl[k, 2, d] = (1.0 - lam[k]) * c[k, d] + lam[k] * c[0, d]
        else:
            for d in range(2):
                ctrl[k, 2, d] = m[m.shape[0] - 1, d]
        for d in range(2):
            ctrl[k, 1, d] = c[k, d]
    for k in range(n):
        for d in range(2):
            if k > 0:
                ctrl[k, 0, d] = ctrl[k - 1, 2, d]
            elif closed:
                ctrl[k, 0, d] = ctrl[n - 1, 2, d]
            else:
                ctrl[k, 0, d] = m[0, d]
    return ctrl


def _output_segments(
    solved: _Solved, ctrl3: FloatArray
) -> tuple[FloatArray, tuple[str, ...], int | None, FloatArray | None]:  # noqa: E501
    """Segments as returned: controls, kinds, basis kind (None: polynomial) and shapes.

    εκ cubics become ordinary cubic Béziers (Q₀, (1−a)Q₀ + a·c, a·c + (1−a)Q₂, Q₂), exactly
    ([MIU21] eq. 2); rational and trigonometric segments keep (Q₀, c, Q₂) and their basis.
    """
    if solved.straight or solved.code == local_global.KAPPA:
        return ctrl3, solved.kinds, None, None
    assert solved.shapes is not None
    m = len(ctrl3)
    if solved.code == bases.EPSILON:
        a = solved.shapes[:, None]
        q0, c, q2 = ctrl3[:, 0], ctrl3[:, 1], ctrl3[:, 2]
        cubic = np.stack([q0, (1.0 - a) * q0 + a * c, a * c + (1.0 - a) * q2, q2], axis=1)
        return cubic, ("cubic",) * m, None, solved.shapes
    return ctrl3, (BASIS_TYPES[solved.code],) * m, solved.code, solved.shapes


def _residuals(
    solved: _Solved, ss: SegmentSet, pts: FloatArray, closed: bool, worst_mismatch: float
) -> dict[str, float]:
    """Residuals of the three solved conditions, in the unit box.

    ``vertex`` is max |t_i − clip(t̃_i, 0, 1)| with t̃_i the Newton estimate of the |κ|
    maximum of segment i from the family's own vertex condition (eq. 4.5 for κ, the
    h-function of :mod:`solver.generic` otherwise).
    """
    on = ss.evaluate(solved.seg_of_point, solved.t_of_point)
    interp = float(np.max(np.hypot(*(on - pts).T)))
    return {"interpolation": interp, "vertex": _vertex_residual(solved, ss, pts, closed),
            "curvature": worst_mismatch}  # fmt: skip


def _vertex_residual(solved: _Solved, ss: SegmentSet, pts: FloatArray, closed: bool) -> float:
    """:func:`_residuals`' ``vertex``: max |t_i − clip(t̃_i, 0, 1)| (unit box)."""
    t = solved.t_of_point
    off = 0 if closed else 1
    m = len(solved.controls)
    shapes = solved.shapes if solved.shapes is not None else np.ones(m)
    miss = local_global.vertex_misses(solved.code, solved.controls, t[off : off + m].copy(),
                                      pts[off : off + m].copy(), shapes)  # fmt: skip
    suspect = np.flatnonzero(miss > 0.0) if solved.code != local_global.KAPPA else np.zeros(0, dtype=np.int64)
    if len(suspect):
        # an arc of constant |κ| (a circle) has every parameter as a maximum: h ≡ 0 there
        grid = np.linspace(0.0, 1.0, 9)
        k = np.abs(ss.curvature(np.repeat(suspect, 9), np.tile(grid, len(suspect)))).reshape(-1, 9)
        flat = np.ptp(k, axis=1) <= CONSTANT_CURVATURE * np.max(k, axis=1)
        miss[suspect[flat]] = 0.0
    return float(np.max(miss)) if m else 0.0


def _approach_note(t: FloatArray, max_iterations: int) -> list[str]:
    """The note of a solve stopped with parameters still approaching a segment end (NEAR_BOUND)."""
    gap = np.minimum(t, 1.0 - t)
    near = int(np.count_nonzero((gap > 0.0) & (gap < NEAR_BOUND)))
    if not near:
        return []
    more = "a higher max_iterations may let it finish; " if max_iterations < 20_000 else ""
    return [f"stopped at max_iterations ({max_iterations}) with {near} of {len(t)} point parameters within "
            f"{NEAR_BOUND:g} of their segment's end and still approaching it (boundary solutions, where the curve "
            "passes the point flattest, which the iteration reaches slowly: typical of densely sampled points); "
            f"{more}fewer points (about one per bend of the shape) solve at once"]  # fmt: skip


def _assemble(
    pts: FloatArray,
    closed: bool,
    family: str,
    frame: Frame,
    merged: Merged,
    kept_input: IntArray,
    solved: _Solved,
    opts: Options,
    warm_note: str,
    measure: bool = True,
    peaks: bool = False,
) -> Curve:
    """Stage 5: input coordinates, measured diagnostics (unless ``measure`` is False), state.

    ``peaks`` finds the |κ| peaks (``diagnostics.peaks``, ``off_point_peaks``) even when
    ``measure`` is False: automatic rational weights decide their tension retry on them;
    joins and per-point reports stay unmeasured then.
    """
    unit_ctrl, kinds, basis, shapes = _output_segments(solved, solved.controls)
    ctrl = frame.from_unit(unit_ctrl)
    if not _finite(ctrl):
        raise NonFiniteResultError("the curve has non-finite control points", field="points")
    ss_unit = SegmentSet(unit_ctrl, basis, shapes if basis is not None else None)
    ss = SegmentSet(ctrl, basis, shapes if basis is not None else None)
    distinct = frame.from_unit(merged.points)
    # measured once, in input units (the mismatch is relative, the straight test scaled)
    ja = join_arrays(ss, closed, frame.scale) if kinds[0] != "line" else None
    curved = (
        np.asarray(ja["mismatch"])[~np.asarray(ja["straight"], dtype=bool)] if ja is not None else np.zeros(0)
    )
    worst_mismatch = float(curved.max()) if len(curved) else 0.0
    joins = joins_from(ja) if ja is not None and measure else []
    if solved.straight:
        residuals = {"interpolation": 0.0, "vertex": 0.0, "curvature": 0.0}
        on = ss_unit.evaluate(solved.seg_of_point, solved.t_of_point)
        residuals["interpolation"] = float(np.max(np.hypot(*(on - merged.points).T)))
    else:
        residuals = _residuals(solved, ss_unit, merged.points, closed, worst_mismatch)
    found = (
        find_peaks(ss, closed, distinct, solved.seg_of_point, solved.t_of_point, opts.samples, frame.scale,
                   opts.peak_tolerance, kept_input)
        if measure or peaks
        else []
    )  # fmt: skip
    if measure:
        reports, errors = point_reports(ss, closed, distinct, solved.seg_of_point, solved.t_of_point, found,
                                        merged.source, merged.dropped, solved.boundary, kept_input)  # fmt: skip
    else:
        reports = []
        joins = []
        on = ss.evaluate(solved.seg_of_point, solved.t_of_point)
        errors = np.hypot(*(on - distinct).T)
    diag = frame.scale * float(np.hypot(*(merged.points.max(axis=0) - merged.points.min(axis=0))))
    max_err = float(errors.max()) if len(errors) else 0.0
    notes: list[str] = []
    if not measure:
        notes.append(_NOT_MEASURED if not peaks else
                     "diagnostics not measured but for the peaks (measure=False)")  # fmt: skip
    if merged.dropped:
        notes.append(f"merged coincident neighbours: input indices {merged.dropped}")
    if solved.straight and max_err > NEAR_COLLINEAR * diag:
        notes.append(f"the points lie within {max_err:.2e} (input units) of one line, under collinear_tolerance "
                     f"({opts.collinear_tolerance:g} of the diagonal): the curve is straight, through the first and last point and within that "
                     "distance of the others, and has no curvature maxima (a κ-curve's cannot be placed in "
                     "float64 arithmetic this close to a line)")  # fmt: skip
    elif solved.straight:
        notes.append(LINE_NOTE)
    status = solved.status
    if status == "converged" and residuals["vertex"] > VERTEX_SLACK:
        # the conditions hold but some t_i sits at a minimum of |κ| (possible for weights
        # below 1 and the trigonometric basis): not the curve that was asked for
        status = "curvature-minimum"
        notes.append("some points sit at a minimum of |κ| on their segment (see points[].local_max)")
    if solved.floor_step > 0.0:
        notes.append(f"converged at the rounding floor: every residual is below 1e-8, but the last Newton steps "
                     f"still moved the unknowns by up to {solved.floor_step:.1e} (unit box; the tolerance is "
                     f"{opts.tolerance:g}): rounding limits how exactly the curvature maxima of nearly straight "
                     "segments can be placed")  # fmt: skip
    if status == "max-iterations" and solved.state is not None:
        notes.extend(_approach_note(solved.state[2], opts.max_iterations))
    elif status == "stalled":
        notes.append(STALLED_NOTE.format(iterations=solved.iterations))
    notes.extend(off_point_notes(found))
    ends = {0, len(pts) - 1} if not closed else set()
    flat = [r.index for r in reports if not r.local_max and r.index not in ends and r.merged_into is None]
    if flat and not solved.straight and measure:
        notes.append(f"input points {flat} are not local maxima of |κ| on the returned curve (a boundary "
                     "solution or an arc of constant |κ| between larger maxima); see points[].local_max")  # fmt: skip
    diagnostics = Diagnostics(
        converged=status == "converged",
        status=status,
        iterations=solved.iterations,
        plain_iterations=solved.plain,
        newton_iterations=solved.newton,
        residuals=residuals,
        max_interpolation_error=max_err,
        max_interpolation_error_relative=max_err / diag if diag > 0 else 0.0,
        max_g1_angle=max((j.g1_angle for j in joins), default=0.0),
        max_curvature_mismatch=max((j.mismatch for j in joins if not j.straight), default=0.0),
        inflections=[j.index for j in joins if j.inflection],
        straight_joins=[j.index for j in joins if j.straight],
        boundary_points=sorted(int(kept_input[b]) for b in solved.boundary),
        peaks=found,
        off_point_peaks=[p for p in found if p.point is None],
        joins=joins,
        points=reports,
        merged=merged.dropped,
        warm_start=warm_note,
        straight=solved.straight,
        notes=notes,
    )
    state = None
    if solved.state is not None:
        c, lam, t = solved.state
        state = CurveState(closed=closed, controls=frame.from_unit(c), ratios=lam.copy(), parameters=t.copy())
    seg_in = solved.seg_of_point[merged.source]
    t_in = solved.t_of_point[merged.source]
    return Curve(ctrl, kinds, closed, family, pts, seg_in, t_in, diagnostics, state, basis, shapes)
