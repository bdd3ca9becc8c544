"""``simplify``'s removals and polish of κ pieces (:func:`solver.raster.fit._prune`, ``_polish``), compiled.

For the κ family with its defaults, ``simplify`` spent ~2/3 of its time in Python around
compiled kernels: each removal trial is a warm refit and a measurement, each polish a
Levenberg–Marquardt loop (:func:`solver.raster.fit._box_lm`) whose every evaluation is a
warm refit, an exact projection, and (at taken points) the implicit-function Jacobian. Here
those loops run as compiled calls over the very kernels the Python code calls, in the same
order on the same numbers (refits :func:`solver.raster.kappa_loop._solve`, projections
:func:`solver.raster.fit._project_local`, sensitivities
:func:`solver.local_global.point_sensitivity`, offsets' Jacobian
:func:`solver.raster.fit._offset_jacobian`, normal equations and trust-region steps, and the
dot products and pairwise sums of :mod:`solver.raster.fit`), so the outcome is the Python
code's bit for bit (``tests/raster/test_fit_parts.py`` compares them on every sample).

What the Python code does beyond those kernels is left to it, as in
:mod:`solver.raster.kappa_loop`: a refit that :func:`solver.fitting.refit_kappa` would hand
to :func:`solver.fit` makes these calls give up (``BAILED``) and the caller runs that polish,
or that one removal trial, in Python instead.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver import rational
from solver.jit import runtime_bool, runtime_int
from solver.local_global import KAPPA, point_sensitivity
from solver.points import FloatArray, IntArray
from solver.raster.fit import (
    POLISH_PREDICT,
    _dot,
    _lm_judge,
    _lm_step,
    _lm_trial,
    _normal_equations,
    _offset_jacobian,
    _pairwise_sum,
    _predicted,
    _project_local,
    _spans,
    _trace_gaps,
)
from solver.raster.kappa_loop import _checked_max, _gather, _measure, _solve

#: Outcomes: DONE (the answer is the Python code's), BAILED (run the Python code instead), ENDED
#: (:func:`prune`: too few points left to drop one, the Python loop's ``break``).
DONE, BAILED, ENDED = 0, 1, 2

_EMPTY_I = np.zeros(0, dtype=np.int64)


@njit(cache=True, error_model="numpy")
def _sensitivity(
    at: FloatArray, closed: bool, c: FloatArray, lam: FloatArray, t: FloatArray, which: IntArray, dirs: FloatArray
) -> tuple[bool, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """:func:`solver.fitting.kappa_sensitivity` of the κ-curve (c, λ, t) through ``at``: ok, dc, dλ, dt."""
    n = c.shape[0]
    off = 0 if closed else 1
    lox, hix, loy, hiy = at[0, 0], at[0, 0], at[0, 1], at[0, 1]
    for i in range(1, at.shape[0]):
        lox, hix = min(lox, at[i, 0]), max(hix, at[i, 0])
        loy, hiy = min(loy, at[i, 1]), max(hiy, at[i, 1])
    scale = max(hix - lox, hiy - loy)
    cx, cy = 0.5 * (lox + hix), 0.5 * (loy + hiy)
    if not scale > 0.0 or scale <= 4.0 * np.finfo(np.float64).eps * max(abs(cx), abs(cy)):
        return False, np.zeros((0, n, 2)), np.zeros((0, n)), np.zeros((0, n))
    k = which - off
    if at.shape[0] != n + 2 * off or (k.shape[0] and (k.min() < 0 or k.max() >= n)):
        return False, np.zeros((0, n, 2)), np.zeros((0, n)), np.zeros((0, n))
    unit = np.empty_like(at)
    for i in range(at.shape[0]):
        unit[i, 0] = (at[i, 0] - cx) / scale
        unit[i, 1] = (at[i, 1] - cy) / scale
    cu = np.empty_like(c)
    for i in range(n):
        cu[i, 0] = (c[i, 0] - cx) / scale
        cu[i, 1] = (c[i, 1] - cy) / scale
    ok, dc, dl, dt = point_sensitivity(runtime_int(KAPPA), runtime_int(rational.FIXED), np.ones(n), np.ones(n), unit, closed, cu, lam.copy(),
                                       t.copy(), k, dirs)  # fmt: skip
    if not ok:
        return False, np.zeros((0, n, 2)), np.zeros((0, n)), np.zeros((0, n))
    return True, dc, dl / scale, dt / scale


@njit(cache=True, error_model="numpy")
def _positions(base: FloatArray, mv: IntArray, nrm: FloatArray, tan: FloatArray, x: FloatArray) -> FloatArray:
    """The polish's point positions at moves ``x`` (normal, tangent amounts per movable point)."""
    p = base.copy()
    for j in range(mv.shape[0]):
        for d in range(2):
            p[mv[j], d] = p[mv[j], d] + (x[2 * j] * nrm[j, d] + x[2 * j + 1] * tan[j, d])
    return p


@njit(cache=True, error_model="numpy")
def _evaluate(
    x: FloatArray, base: FloatArray, mv: IntArray, nrm: FloatArray, tan: FloatArray, closed: bool, c: FloatArray,
    lam: FloatArray, t: FloatArray, cfg: FloatArray, lo: IntArray, hi: IntArray, at_pts: FloatArray,
    at_normals: FloatArray,
) -> tuple[bool, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, IntArray, FloatArray, int]:  # fmt: skip
    """The polish's residuals at ``x``: the warm refit (cold where that fails) and the checked offsets.

    Returns (ok, controls, c, λ, t, offsets, segments, parameters, steps); not ok: the cold
    refit failed too, where the Python polish calls :func:`solver.fit` (bail).
    """
    at = _positions(base, mv, nrm, tan, x)
    ok, ctrl, c1, l1, t1, spent = _solve(at, closed, runtime_bool(True), c, lam, t, cfg)
    if not ok:
        ok, ctrl, c1, l1, t1, spent = _solve(at, closed, runtime_bool(False), np.zeros((0, 2)), np.zeros(0), np.zeros(0), cfg)
        if not ok:
            return False, ctrl, c1, l1, t1, np.zeros(0), _EMPTY_I, np.zeros(0), 0
    _, off, seg, par = _project_local(ctrl, closed, lo, hi, at_pts, at_normals)
    return True, ctrl, c1, l1, t1, off, seg, par, spent


@njit(cache=True, error_model="numpy")
def _lm(
    base: FloatArray, mv: IntArray, nrm: FloatArray, tan: FloatArray, closed: bool, c: FloatArray, lam: FloatArray,
    t: FloatArray, cfg: FloatArray, lo: IntArray, hi: IntArray, at_pts: FloatArray, at_normals: FloatArray,
    which: IntArray, dirs: FloatArray, near: IntArray, band: int, lower: FloatArray, upper: FloatArray,
    max_nfev: int, xtol: float, ftol: float,
) -> tuple[bool, FloatArray, FloatArray, FloatArray, FloatArray, int]:  # fmt: skip
    """``fit._box_lm`` over the polish's residuals and normal equations (see there), from x = 0.

    Each trial's refit starts at the prediction from the latest normal equations' point
    (``fit.POLISH_PREDICT``). Returns (ok, x, c, λ, t, steps): the solution and its own
    evaluation's state (the final refit's warm start, as the Python polish keeps it); not ok:
    bail.
    """
    q = lower.shape[0]
    near_upper = upper - 1e-9 * np.abs(upper)
    near_lower = lower + 1e-9 * np.abs(lower)
    x = np.zeros(q)
    steps = 0
    ok, ctrl, c, lam, t, r, seg, par, spent = _evaluate(x, base, mv, nrm, tan, closed, c, lam, t, cfg, lo, hi,
                                                        at_pts, at_normals)  # fmt: skip
    if not ok:
        return False, x, c, lam, t, steps
    steps += spent
    cost = _dot(r, r)
    nfev = 1
    c_x, l_x, t_x = c, lam, t  # the state at x
    a, g, dc, dl, dt = _normal(base, mv, nrm, tan, x, closed, ctrl, c, lam, t, seg, par, at_pts, at_normals, which,
                               dirs, near, band, r)  # fmt: skip
    radius = 1.0
    mu = 0.0
    while nfev < max_nfev:
        step, mu, stop = _lm_step(a, g, x, near_lower, near_upper, radius, mu)
        if stop:
            break
        trial, s, size, short = _lm_trial(x, step, lower, upper, xtol)
        if short:
            break
        if POLISH_PREDICT and dc.shape[0] == q:
            c, lam, t = _predicted(c_x, l_x, t_x, dc, dl, dt, trial - x)
        ok, ctrl, c, lam, t, r_t, seg, par, spent = _evaluate(trial, base, mv, nrm, tan, closed, c, lam, t, cfg, lo,
                                                              hi, at_pts, at_normals)  # fmt: skip
        if not ok:
            return False, x, c, lam, t, steps
        steps += spent
        nfev += 1
        cost_t = _dot(r_t, r_t)
        radius, take, small = _lm_judge(a, g, s, size, cost, cost_t, radius, ftol)
        if take:
            x, r, cost = trial, r_t, cost_t
            c_x, l_x, t_x = c, lam, t
            if small or nfev >= max_nfev:
                break
            a, g, dc, dl, dt = _normal(base, mv, nrm, tan, x, closed, ctrl, c, lam, t, seg, par, at_pts, at_normals,
                                       which, dirs, near, band, r)  # fmt: skip
    if POLISH_PREDICT:
        return True, x, c_x, l_x, t_x, steps
    return True, x, c, lam, t, steps


@njit(cache=True, error_model="numpy")
def _normal(
    base: FloatArray, mv: IntArray, nrm: FloatArray, tan: FloatArray, x: FloatArray, closed: bool,
    ctrl: FloatArray, c: FloatArray, lam: FloatArray, t: FloatArray, seg: IntArray, par: FloatArray,
    at_pts: FloatArray, at_normals: FloatArray, which: IntArray, dirs: FloatArray, near: IntArray, band: int,
    res: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """JᵀJ and Jᵀres of the offsets at ``x`` (the curve there: ``ctrl``, state c, λ, t; nearest ``seg``, ``par``).

    Also the solution's derivatives there (dc, dλ, dt; empty where the Newton matrix is
    singular, and JᵀJ zero), from which the next trial's refit starts (``fit.POLISH_PREDICT``).
    """
    ok, dc, dl, dt = _sensitivity(_positions(base, mv, nrm, tan, x), closed, c, lam, t, which, dirs)
    if ok:
        r, col, v = _offset_jacobian(ctrl, closed, seg, par, at_pts, at_normals, c, lam, dc, dl, near, band)
    else:  # singular: a zero Jacobian, which ends the polish where it is
        r, col, v = _EMPTY_I, _EMPTY_I, np.zeros(0)
    a, g = _normal_equations(r, col, v, res, which.shape[0])
    return a, g, dc, dl, dt


@njit(cache=True, error_model="numpy", nogil=True)
def polish(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: IntArray, closed: bool, c0: FloatArray,
    l0: FloatArray, t0: FloatArray, off0: FloatArray, tolerance: float, check: FloatArray, evals: int, reach: float,
    cfg: FloatArray, move: float, xtol: float, dense: int, band_reach: int,
) -> tuple[int, bool, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, int]:  # fmt: skip
    """``fit._polish`` (implicit Jacobian, LM steps) of the κ-curve with state (c0, λ0, t0) through ``where[idx]``.

    ``off0`` are that curve's offsets (:func:`fit.nearest`). Returns (outcome, kept,
    positions, controls, c, λ, t, distances, offsets, steps); kept False: the curve stays as
    it was (the rest then meaningless but the steps).
    """
    n = pts.shape[0]
    m = idx.shape[0]
    none3, none2, none1 = np.zeros((0, 3, 2)), np.zeros((0, 2)), np.zeros(0)
    movable = np.empty(m, dtype=np.int64)
    q_mv = 0
    for k in range(m):
        if (closed or 0 < k < m - 1) and check[idx[k]] != 0.0:
            movable[q_mv] = k
            q_mv += 1
    mv = movable[:q_mv]
    rows = np.flatnonzero(check > 0.0)
    count = rows.shape[0]
    if q_mv == 0 or count == 0:
        return DONE, False, where, none3, none2, none1, none1, none1, none1, 0
    lo_all, hi_all = _spans(idx, n, closed)
    lo, hi = lo_all[rows], hi_all[rows]
    at_pts = np.empty((count, 2))
    at_normals = np.empty((count, 2))
    start = np.empty(count)
    for r_ in range(count):
        start[r_] = off0[rows[r_]]
        for d in range(2):
            at_pts[r_, d] = pts[rows[r_], d]
            at_normals[r_, d] = normals[rows[r_], d]
    base = _gather(where, idx)
    nrm = np.empty((q_mv, 2))
    tan = np.empty((q_mv, 2))
    q = 2 * q_mv
    which = np.empty(q, dtype=np.int64)
    dirs = np.empty((q, 2))
    samples = np.empty(q_mv, dtype=np.int64)
    for j in range(q_mv):
        i = idx[mv[j]]
        samples[j] = i
        nrm[j, 0], nrm[j, 1] = normals[i, 0], normals[i, 1]
        tan[j, 0], tan[j, 1] = nrm[j, 1], -nrm[j, 0]
        which[2 * j] = which[2 * j + 1] = mv[j]
        dirs[2 * j, 0], dirs[2 * j, 1] = nrm[j, 0], nrm[j, 1]
        dirs[2 * j + 1, 0], dirs[2 * j + 1, 1] = tan[j, 0], tan[j, 1]
    near = which - (0 if closed else 1)
    band = band_reach + 1 if q > dense else q
    lower, upper = np.full(q, -move), np.full(q, move)
    ok, x, c, lam, t, steps = _lm(base, mv, nrm, tan, closed, c0, l0, t0, cfg, lo, hi, at_pts, at_normals, which,
                                  dirs, near, band, lower, upper, evals, xtol, xtol)  # fmt: skip
    if not ok:
        return BAILED, False, where, none3, none2, none1, none1, none1, none1, steps
    gaps = _trace_gaps(pts, _positions(base, mv, nrm, tan, x)[mv], samples, closed)
    if (gaps > reach).any():
        # once more with the points that went too far off the trace held where they are
        for j in range(q_mv):
            if gaps[j] > reach:
                lower[2 * j] = upper[2 * j] = lower[2 * j + 1] = upper[2 * j + 1] = 0.0
        ok, x, c, lam, t, spent = _lm(base, mv, nrm, tan, closed, c0, l0, t0, cfg, lo, hi, at_pts, at_normals, which,
                                      dirs, near, band, lower, upper, evals, xtol, xtol)  # fmt: skip
        steps += spent
        if not ok:
            return BAILED, False, where, none3, none2, none1, none1, none1, none1, steps
        if (_trace_gaps(pts, _positions(base, mv, nrm, tan, x)[mv], samples, closed) > reach).any():
            return DONE, False, where, none3, none2, none1, none1, none1, none1, steps
    at = _positions(base, mv, nrm, tan, x)
    ok, ctrl, c, lam, t, spent = _solve(at, closed, runtime_bool(True), c, lam, t, cfg)
    if not ok:
        return BAILED, False, where, none3, none2, none1, none1, none1, none1, steps
    steps += spent
    dist, off = _measure(ctrl, closed, idx, pts, normals)
    sq = off[rows] ** 2
    sq0 = start**2
    if _checked_max(dist, check) > tolerance or _pairwise_sum(sq, 0, count) >= _pairwise_sum(sq0, 0, count):
        return DONE, False, where, none3, none2, none1, none1, none1, none1, steps
    out = where.copy()
    for k in range(m):
        out[idx[k], 0], out[idx[k], 1] = at[k, 0], at[k, 1]
    return DONE, True, out, ctrl, c, lam, t, dist, off, steps


@njit(cache=True, error_model="numpy")
def _neighbours(idx: IntArray, k: int, closed: bool) -> tuple[int, int]:
    """The input samples before and after ``idx[k]`` (cyclic if closed; an open piece's ends are never tried)."""
    m = idx.shape[0]
    if closed:
        return idx[(k - 1) % m], idx[(k + 1) % m]
    return idx[k - 1], idx[k + 1]


@njit(cache=True, error_model="numpy")
def _span_samples(a: int, b: int, n: int) -> IntArray:
    """Samples ``a`` … ``b`` of ``n`` (wrapping past the last where ``b`` < ``a``: a closed piece)."""
    if b >= a:
        return np.arange(a, b + 1)
    return np.concatenate((np.arange(a, n), np.arange(0, b + 1)))


@njit(cache=True, error_model="numpy", nogil=True)
def prune(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: IntArray, closed: bool, order: IntArray,
    first: int, stop: int, ctrl: FloatArray, c: FloatArray, lam: FloatArray, t: FloatArray, d: FloatArray,
    tolerance: float, check: FloatArray, cfg: FloatArray, prune_nudge: float, prune_mean: float, evals: int,
    reach: float, move: float, xtol: float, dense: int, band_reach: int, memo: IntArray, hopeless: float,
) -> tuple[int, int, bool, IntArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, int]:  # fmt: skip
    """``fit._prune``'s trials of the points ``order[first:stop]`` (sample indices, each still in ``idx``).

    The curve is (``ctrl``; state c, λ, t) through ``where[idx]``, ``d`` its distances;
    ``memo`` (2, samples) the hopeless trials' neighbours (``fit._prune``), updated in place.
    Returns (outcome, at, changed, indices, positions, controls, c, λ, t, distances, steps):
    DONE, every trial made (``at`` = stop); ENDED, the loop ended before trial ``at`` (too
    few points left); BAILED, trial ``at`` needs the Python code (the ones before it made,
    their outcome returned, ``steps`` theirs). ``changed``: some point was dropped.
    """
    where = where.copy()
    steps = 0
    changed = False
    least = 3 if closed else 2
    rows = np.flatnonzero(check > 0.0)
    n = pts.shape[0]
    for o in range(first, stop):
        i = order[o]
        m = idx.shape[0]
        if m - 1 < least:
            return ENDED, o, changed, idx, where, ctrl, c, lam, t, d, steps
        k = 0
        while idx[k] != i:
            k += 1
        a, b = _neighbours(idx, k, closed)
        if memo[0, i] == a and memo[1, i] == b:
            continue  # hopeless with these very neighbours before (fit.PRUNE_HOPELESS)
        trial = np.concatenate((idx[:k], idx[k + 1 :]))
        j = k if closed else k - 1  # fit._without: the warm start without point k's unknowns
        warm = 0 <= j < c.shape[0] and c.shape[0] >= 2
        if warm:
            c_w = np.concatenate((c[:j], c[j + 1 :]))
            l_w = np.concatenate((lam[:j], lam[j + 1 :]))
            t_w = np.concatenate((t[:j], t[j + 1 :]))
        else:
            c_w, l_w, t_w = np.zeros((0, 2)), np.zeros(0), np.zeros(0)
        ok, ctrl_t, c_t, l_t, t_t, spent = _solve(_gather(where, trial), closed, warm, c_w, l_w, t_w, cfg)
        if not ok:
            return BAILED, o, changed, idx, where, ctrl, c, lam, t, d, steps
        # the span the point leaves first: beyond the polish's reach there, the trial fails
        span = _span_samples(a, b, n)
        lo_w, hi_w = _spans(trial, n, closed)
        d_s = _project_local(ctrl_t, closed, lo_w[span], hi_w[span], pts[span], normals[span])[0]
        near = _checked_max(d_s, check[span])
        if near > hopeless * tolerance:
            memo[0, i], memo[1, i] = a, b
        if near > prune_nudge * tolerance:
            steps += spent
            continue
        d_t, off_t = _measure(ctrl_t, closed, trial, pts, normals)
        worst = _checked_max(d_t, check)
        moved = where
        if tolerance < worst <= prune_nudge * tolerance:
            # just over: a polish of the remaining points may bring it back within tolerance
            status, kept, pos, ctrl_p, c_p, l_p, t_p, d_p, _, used = polish(
                pts, normals, where, trial, closed, c_t, l_t, t_t, off_t, np.inf, check, evals, reach, cfg, move,
                xtol, dense, band_reach,
            )  # fmt: skip
            if status == BAILED:
                return BAILED, o, changed, idx, where, ctrl, c, lam, t, d, steps
            spent += used
            if kept:
                moved, ctrl_t, c_t, l_t, t_t, d_t = pos, ctrl_p, c_p, l_p, t_p, d_p
            worst = _checked_max(d_t, check)
        steps += spent
        inside = d_t[rows]
        mean = _pairwise_sum(inside, 0, inside.shape[0]) / inside.shape[0]
        if worst <= tolerance and mean <= prune_mean * tolerance:
            # kept: the curve without point i, through the (possibly polished) positions
            where = moved.copy()
            idx, ctrl, c, lam, t, d = trial, ctrl_t, c_t, l_t, t_t, d_t
            changed = True
    return DONE, stop, changed, idx, where, ctrl, c, lam, t, d, steps
