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

from dataclasses import dataclass
from typing import Any

import numpy as np

from solver import bezier, local_global
from solver.curve import Curve, CurveState, Diagnostics
from solver.diagnostics import find_peaks, measure_joins, point_reports
from solver.errors import DegenerateCurveError, InvalidOptionError, NonFiniteResultError
from solver.options import Options
from solver.points import FloatArray, Frame, IntArray, Merged, as_points, merge_duplicates

FAMILIES = ("kappa",)
#: Names of families that are planned but not available yet (a clear error, not "unknown").
PLANNED_FAMILIES = ("rational", "epsilon", "epsilon-trig", "hermite")

_STATUS = {
    local_global.CONVERGED: "converged",
    local_global.MAX_ITERATIONS: "max-iterations",
    local_global.NON_FINITE: "non-finite",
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


def fit(
    points: Any,
    closed: bool = False,
    family: str = "kappa",
    *,
    state: CurveState | dict[str, Any] | None = None,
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
    family : {"kappa"}
        Curve family.
    state : CurveState or dict, optional
        Warm start from a previous result's ``state`` (while a point is dragged). A state
        for another point count or closedness is ignored and the diagnostics say so.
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
    opts = Options.from_kwargs(**options)
    pts = as_points(points, closed)
    frame = Frame.of(pts)
    unit = frame.to_unit(pts)
    box = unit.max(axis=0) - unit.min(axis=0)
    diag = float(np.hypot(*box))
    merged = merge_duplicates(unit, closed, opts.merge_tolerance * diag)
    kept_input = np.array([int(np.flatnonzero(merged.source == j)[0]) for j in range(len(merged.points))])
    warm_note = "cold"
    solved = _closed_form(merged.points, closed, opts, diag)
    if solved is None:
        init, warm_note = _initial_guess(merged.points, closed, frame, state)
        solved = _solve_kappa(merged.points, closed, opts, init)
    elif state is not None:
        warm_note = "ignored: this input has a closed-form solution"
    return _assemble(pts, closed, family, frame, merged, kept_input, solved, opts, warm_note)


def _closed_form(m: FloatArray, closed: bool, opts: Options, diag: float) -> _Solved | None:
    """Lines and straight inputs, which have no curvature to place; None for everything else."""
    if not closed and len(m) == 2:
        ctrl = np.array([[m[0], 0.5 * (m[0] + m[1]), m[1]]])
        return _Solved(ctrl, ("line",), np.array([0, 0]), np.array([0.0, 1.0]), set(), "converged",
                       straight=True)  # fmt: skip
    centered = m - m.mean(axis=0)
    _, sv, vt = np.linalg.svd(centered, full_matrices=False)
    off_line = np.abs(centered @ vt[1])
    if float(off_line.max()) > opts.collinear_tolerance * diag:
        return None
    if closed:
        raise DegenerateCurveError(
            'all "points" are collinear: a closed curve through them would fold back on itself',
            indices=range(len(m)),
        )
    along = centered @ vt[0]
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
        if not np.all(np.isfinite(arr)):
            raise InvalidOptionError(f'"{name}" must be finite', field=name)
    if np.any(state.ratios <= 0.0) or np.any(state.ratios > 1.0):
        raise InvalidOptionError('"state.ratios" must lie in (0, 1]', field="state.ratios")
    if np.any(state.parameters < 0.0) or np.any(state.parameters > 1.0):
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
    return (c.copy(), lam, state.parameters.copy()), "used"


def _solve_kappa(
    m: FloatArray,
    closed: bool,
    opts: Options,
    init: tuple[FloatArray, FloatArray, FloatArray] | None,
) -> _Solved:
    """Stage 4 for the κ family: unknowns (c, λ, t) through the shared skeleton."""
    n = len(m) if closed else len(m) - 2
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
    status, iters, plain, newton, _, _ = local_global.solve(
        local_global.KAPPA, m, closed, c, lam, t,
        warmup, switch, opts.newton_attempt, opts.halvings,
        opts.method == "newton", opts.tolerance, opts.residual_tolerance, opts.max_iterations,
    )  # fmt: skip
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(lam)) and np.all(np.isfinite(t))):
        raise NonFiniteResultError("the κ-curve solve produced non-finite numbers", field="points")
    ctrl = quadratic_controls(m, closed, c, lam)
    if closed:
        seg = np.arange(n)
        tt = t.copy()
    else:
        seg = np.concatenate([[0], np.arange(n), [n - 1]])
        tt = np.concatenate([[0.0], t, [1.0]])
    off = 0 if closed else 1
    boundary = {int(k + off) for k in np.flatnonzero((t <= 0.0) | (t >= 1.0))}
    return _Solved(ctrl, ("quadratic",) * n, seg, tt, boundary, _STATUS[int(status)],
                   int(iters), int(plain), int(newton), (c, lam, t))  # fmt: skip


def quadratic_controls(m: FloatArray, closed: bool, c: FloatArray, lam: FloatArray) -> FloatArray:
    """Segments (Q_{k,0}, c_k, Q_{k,2}) from middles and join ratios (eq. 5.4), shape (n, 3, 2)."""
    n = len(c)
    if closed:
        c_prev = np.roll(c, 1, axis=0)
        l_prev = np.roll(lam, 1)
        c_next = np.roll(c, -1, axis=0)
    else:
        c_prev = np.vstack([m[:1], c[:-1]])
        l_prev = np.concatenate([[0.0], lam[:-1]])
        c_next = np.vstack([c[1:], m[-1:]])
    q0 = (1.0 - l_prev)[:, None] * c_prev + l_prev[:, None] * c
    q1 = (1.0 - lam)[:, None] * c + lam[:, None] * c_next
    ctrl = np.stack([q0, c, q1], axis=1)
    if not closed:
        ctrl[0, 0] = m[0]
        ctrl[n - 1, 2] = m[-1]
    return ctrl


def _residuals(
    ctrl: FloatArray, pts: FloatArray, seg: IntArray, t: FloatArray, closed: bool
) -> dict[str, float]:
    """Residuals of the three solved conditions, in the unit box."""
    on = bezier.evaluate(ctrl[seg], t[:, None])[:, 0]
    interp = float(np.max(np.hypot(*(on - pts).T)))
    q0, c, q1 = ctrl[:, 0], ctrl[:, 1], ctrl[:, 2]
    d = q0 - 2.0 * c + q1
    dd = np.sum(d * d, axis=1)
    own = t[np.arange(len(ctrl)) + (0 if closed else 1)]
    safe = np.where(dd > 0.0, dd, 1.0)
    vertex_t = np.where(dd > 0.0, np.sum((q0 - c) * d, axis=1) / safe, own)  # eq. 4.5
    vertex = float(np.max(np.abs(own - np.clip(vertex_t, 0.0, 1.0))))
    joins = measure_joins(ctrl, closed)
    curv = max((j.mismatch for j in joins if not j.straight), default=0.0)
    return {"interpolation": interp, "vertex": vertex, "curvature": curv}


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
) -> Curve:
    """Stage 5: input coordinates, measured diagnostics, warm-start state."""
    ctrl = frame.from_unit(solved.controls)
    if not np.all(np.isfinite(ctrl)):
        raise NonFiniteResultError("the curve has non-finite control points", field="points")
    distinct = frame.from_unit(merged.points)
    if solved.straight:
        residuals = {"interpolation": 0.0, "vertex": 0.0, "curvature": 0.0}
        on = bezier.evaluate(solved.controls[solved.seg_of_point], solved.t_of_point[:, None])[:, 0]
        residuals["interpolation"] = float(np.max(np.hypot(*(on - merged.points).T)))
    else:
        residuals = _residuals(solved.controls, merged.points, solved.seg_of_point, solved.t_of_point, closed)
    peaks = find_peaks(ctrl, closed, distinct, solved.seg_of_point, solved.t_of_point,
                       opts.samples, frame.scale, opts.peak_tolerance, kept_input)  # fmt: skip
    joins = measure_joins(ctrl, closed, frame.scale) if solved.kinds[0] != "line" else []
    reports, errors = point_reports(ctrl, distinct, solved.seg_of_point, solved.t_of_point, peaks,
                                    merged.source, merged.dropped, solved.boundary, kept_input)  # fmt: skip
    diag = frame.scale * float(np.hypot(*(merged.points.max(axis=0) - merged.points.min(axis=0))))
    max_err = float(errors.max()) if len(errors) else 0.0
    notes: list[str] = []
    if merged.dropped:
        notes.append(f"merged coincident neighbours: input indices {merged.dropped}")
    if solved.straight:
        notes.append("the points are collinear: the curve is straight and has no curvature maxima")
    diagnostics = Diagnostics(
        converged=solved.status == "converged",
        status=solved.status,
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
        peaks=peaks,
        off_point_peaks=[p for p in peaks if p.point is None],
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
    return Curve(ctrl, solved.kinds, closed, family, pts, seg_in, t_in, diagnostics, state)
