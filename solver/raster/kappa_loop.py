"""The κ-curve refinement loop of :func:`solver.raster.fit._refine`, compiled.

For the vectorize defaults (family ``kappa`` with no options) the insertion rounds, their
nudges and the final nudges of a piece (see :mod:`solver.raster.fit`) run here as one
compiled call instead of ~40 Python-level steps per round, each a few microseconds of
interpreter work around a compiled kernel: the refits (:func:`solver.fitting._refit_solve`,
what :func:`solver.fitting.refit_kappa` calls), the exact projections
(:func:`solver.raster.fit._project_local`), the nudge rounds (:func:`solver.raster.fit._nudged`)
and numpy's pairwise means (:func:`solver.raster.fit._pairwise_sum`) are the very kernels the
Python loop calls, in the same order on the same numbers, so the outcome is the Python
loop's bit for bit (``tests/raster/test_fit_parts.py`` compares them on every sample, and
on pieces of synthetic sketches).

Whatever the Python loop does other than those kernels is left to it: a refit that
:func:`~solver.fitting.refit_kappa` would hand to :func:`solver.fit` (points too few,
straight or coincident; a solve that did not converge) makes this loop give up
(``BAILED``) and the caller runs the Python loop from the start instead, as it would have.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.fitting import _refit_solve
from solver.jit import runtime_bool, runtime_int
from solver.points import FloatArray, IntArray
from solver.raster.fit import _nudged, _pairwise_sum, _project_local, _spans

#: Outcomes of :func:`refine`.
DONE, BAILED = 0, 1


@njit(cache=True, error_model="numpy")
def _solve(
    at: FloatArray, closed: bool, warm: bool, c0: FloatArray, l0: FloatArray, t0: FloatArray, cfg: FloatArray,
) -> tuple[bool, FloatArray, FloatArray, FloatArray, FloatArray, int]:  # fmt: skip
    """``fit._refit`` of ``at`` for κ: an open pair's line (``fitting.line_curve``), else ``_refit_solve``.

    ``cfg`` holds refit_kappa's options (:func:`config`). Returns (ok, controls, c, λ, t,
    steps); not ok where the Python loop would call :func:`solver.fit`.
    """
    n = at.shape[0]
    if n == 2 and not closed:
        # line_curve: the control points through the unit box and back, as fit's are
        lox, hix = min(at[0, 0], at[1, 0]), max(at[0, 0], at[1, 0])
        loy, hiy = min(at[0, 1], at[1, 1]), max(at[0, 1], at[1, 1])
        scale = max(hix - lox, hiy - loy)
        cx, cy = 0.5 * (lox + hix), 0.5 * (loy + hiy)
        if not (np.isfinite(scale) and np.isfinite(cx) and np.isfinite(cy)):
            return False, np.zeros((0, 3, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0), 0
        if not scale > 0.0 or scale <= 4.0 * np.finfo(np.float64).eps * max(abs(cx), abs(cy)):
            return False, np.zeros((0, 3, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0), 0
        ctrl = np.empty((1, 3, 2))
        m0x, m0y = (at[0, 0] - cx) / scale, (at[0, 1] - cy) / scale
        m1x, m1y = (at[1, 0] - cx) / scale, (at[1, 1] - cy) / scale
        ctrl[0, 0, 0], ctrl[0, 0, 1] = m0x * scale + cx, m0y * scale + cy
        ctrl[0, 1, 0], ctrl[0, 1, 1] = 0.5 * (m0x + m1x) * scale + cx, 0.5 * (m0y + m1y) * scale + cy
        ctrl[0, 2, 0], ctrl[0, 2, 1] = m1x * scale + cx, m1y * scale + cy
        for q in range(3):
            if not (np.isfinite(ctrl[0, q, 0]) and np.isfinite(ctrl[0, q, 1])):
                return False, np.zeros((0, 3, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0), 0
        return True, ctrl, np.zeros((0, 2)), np.zeros(0), np.zeros(0), 0
    if n < 3:
        return False, np.zeros((0, 3, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0), 0
    return _refit_solve(at, closed, warm, c0, l0, t0, cfg[0], cfg[1], int(cfg[2]), cfg[3], int(cfg[4]),
                        int(cfg[5]), cfg[6], cfg[7], int(cfg[8]), int(cfg[9]))  # fmt: skip


@njit(cache=True, error_model="numpy")
def _gather(where: FloatArray, idx: IntArray) -> FloatArray:
    at = np.empty((idx.shape[0], 2))
    for j in range(idx.shape[0]):
        at[j, 0] = where[idx[j], 0]
        at[j, 1] = where[idx[j], 1]
    return at


@njit(cache=True, error_model="numpy")
def _checked_max(d: FloatArray, check: FloatArray) -> float:
    """``float((d * check).max())``."""
    best = d[0] * check[0]
    for j in range(1, d.shape[0]):
        v = d[j] * check[j]
        if v > best or np.isnan(v):
            best = v
    return float(best)


@njit(cache=True, error_model="numpy")
def _abs_mean(off: FloatArray) -> float:
    """``float(np.abs(off).mean())`` (numpy's pairwise sum)."""
    a = np.abs(off)
    return float(_pairwise_sum(a, 0, a.shape[0]) / a.shape[0])


@njit(cache=True, error_model="numpy")
def _nudge(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: IntArray, closed: bool, ctrl: FloatArray,
    c: FloatArray, lam: FloatArray, t: FloatArray, rounds: int, tolerance: float, check: FloatArray,
    d: FloatArray, off: FloatArray, reach: float, gain: float, most: float, cfg: FloatArray,
) -> tuple[bool, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, int]:  # fmt: skip
    """``fit._nudge`` for κ (see there). Returns (ok, positions, controls, c, λ, t, d, off, steps); not ok: bail."""
    n = pts.shape[0]
    count = idx.shape[0]
    centre = np.empty(count, dtype=np.int64)
    start = np.empty(count, dtype=np.int64)
    length = np.empty(count, dtype=np.int64)
    q = 0
    for k in range(count):
        i = idx[k]
        if (not closed and (k == 0 or k == count - 1)) or check[i] == 0.0:
            continue
        if closed:
            before = idx[k - 1] if k > 0 else idx[count - 1] - n
            after = idx[k + 1] if k < count - 1 else idx[0] + n
        else:
            before = idx[k - 1] if k > 0 else idx[0]
            after = idx[k + 1] if k < count - 1 else idx[count - 1]
        lo, hi = (before + i) // 2, (i + after) // 2
        if not closed:
            lo, hi = max(lo, 0), min(hi, n - 1)
        centre[q] = i
        start[q] = lo % n if closed else lo
        length[q] = hi - lo + 1
        q += 1
    pos = where.copy()
    if q == 0:
        return True, pos, ctrl, c, lam, t, d, off, 0
    centre, start, length = centre[:q], start[:q], length[:q]
    best = _abs_mean(off)
    steps = 0
    for _ in range(rounds):
        trial = _nudged(pos, off, normals, centre, start, length, closed, gain, most, pts, reach)
        ok, ctrl_t, c_t, l_t, t_t, spent = _solve(_gather(trial, idx), closed, runtime_bool(True), c, lam, t, cfg)
        if not ok:
            return False, pos, ctrl, c, lam, t, d, off, steps
        steps += spent
        d_t, off_t = _measure(ctrl_t, closed, idx, pts, normals)
        mean_t = _abs_mean(off_t)
        if mean_t >= best or _checked_max(d_t, check) > tolerance:
            break
        best, pos, ctrl, c, lam, t, d, off = mean_t, trial, ctrl_t, c_t, l_t, t_t, d_t, off_t
    return True, pos, ctrl, c, lam, t, d, off, steps


@njit(cache=True, error_model="numpy")
def _measure(
    ctrl: FloatArray, closed: bool, idx: IntArray, pts: FloatArray, normals: FloatArray
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """``fit.nearest`` of a curve with one segment per input sample ``idx``: distances, offsets."""
    lo_w, hi_w = _spans(idx, pts.shape[0], closed)
    dist, off, _, _ = _project_local(ctrl, closed, lo_w, hi_w, pts, normals)
    return dist, off


@njit(cache=True, error_model="numpy")
def _cold_fit(
    where: FloatArray, idx: IntArray, closed: bool, pts: FloatArray, normals: FloatArray, cfg: FloatArray
) -> tuple[bool, FloatArray, FloatArray, FloatArray, FloatArray, int, FloatArray, FloatArray]:  # fmt: skip
    """A round's cold refit through ``where[idx]`` and its measurement (ok False: hand back)."""
    none2, none1 = np.zeros((0, 2)), np.zeros(0)
    ok, ctrl, c, lam, t, spent = _solve(_gather(where, idx), closed, runtime_bool(False), none2, none1, none1, cfg)
    if not ok:
        return False, ctrl, c, lam, t, spent, none1, none1
    dist, off = _measure(ctrl, closed, idx, pts, normals)
    return True, ctrl, c, lam, t, spent, dist, off


@njit(cache=True, error_model="numpy")
def _argmax(a: FloatArray, idx: IntArray, lo: int, hi: int) -> int:
    """Position (from ``lo``) of the first largest of ``a[idx[lo:hi]]``, as ``np.argmax``."""
    best = lo
    for j in range(lo + 1, hi):
        v = a[idx[j]]
        if v > a[idx[best]] or (np.isnan(v) and not np.isnan(a[idx[best]])):
            best = j
    return best - lo


@njit(cache=True, error_model="numpy")
def _off_the_lines(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: IntArray, closed: bool, tolerance: float,
    check: FloatArray, straight: np.ndarray, line_mean: float, ctrl: FloatArray, c: FloatArray, lam: FloatArray,
    t: FloatArray, d: FloatArray, cfg: FloatArray,
) -> tuple[bool, IntArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, int]:  # fmt: skip
    """``fit._off_the_lines`` for κ: (ok, indices, controls, c, λ, t, distances, steps); not ok: bail."""
    count = idx.shape[0]
    lines = np.empty(count, dtype=np.int64)  # the points on lines, in order
    m = 0
    for k in range(count):
        if straight[idx[k]]:
            lines[m] = idx[k]
            m += 1
    steps = 0
    if m == 0:
        return True, idx, ctrl, c, lam, t, d, steps
    rows = np.flatnonzero(check > 0.0)
    least = 3 if closed else 2
    # attempt 0: every point on a line at once (done if kept); then, with two or more, each alone
    for attempt in range(1 if m == 1 else m + 1):
        keep = np.empty(idx.shape[0], dtype=np.bool_)
        for k in range(idx.shape[0]):
            keep[k] = (not straight[idx[k]]) if attempt == 0 else idx[k] != lines[attempt - 1]
        trial = idx[keep]
        if trial.shape[0] < least:
            continue
        ok, ctrl_t, c_t, l_t, t_t, spent = _solve(_gather(where, trial), closed, runtime_bool(False), np.zeros((0, 2)), np.zeros(0),
                                                  np.zeros(0), cfg)  # fmt: skip
        if not ok:
            return False, idx, ctrl, c, lam, t, d, steps
        steps += spent
        d_t, _ = _measure(ctrl_t, closed, trial, pts, normals)
        if rows.shape[0] == 0 or _checked_max(d_t, check) > tolerance:
            continue
        inside = d_t[rows]
        if _pairwise_sum(inside, 0, inside.shape[0]) / inside.shape[0] <= line_mean:
            idx, ctrl, c, lam, t, d = trial, ctrl_t, c_t, l_t, t_t, d_t
            if attempt == 0:
                break
    return True, idx, ctrl, c, lam, t, d, steps


@njit(cache=True, error_model="numpy", nogil=True)
def refine(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx0: IntArray, closed: bool, tolerance: float,
    max_rounds: int, sharpness: FloatArray, check: FloatArray, snap: int, straight: np.ndarray, run: IntArray,
    quick: bool, nudge_start: float, nudge_final: int, reach: float, gain: float, most: float,
    bend_progress: float, line_mean: float, cfg: FloatArray,
) -> tuple[int, IntArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, int, int]:  # fmt: skip
    """The rounds, the drop of points on lines and the final nudges of ``fit._refine`` for κ; see the module docstring.

    ``line_mean``: the mean bound of :func:`_off_the_lines` (negative: no drop, ``fit.LINE_DROP`` off).

    It releases the GIL (``solver.raster.fit`` runs a path's pieces on threads).
    ``where`` is not changed: the positions come back. Returns (outcome, indices, positions,
    distances, controls, c, λ, t, rounds, steps); outcome BAILED: the caller runs the Python
    loop instead (nothing returned is meaningful then).
    """
    n = pts.shape[0]
    where = where.copy()
    idx = idx0.copy()
    d = np.zeros(n)
    steps = 0
    rounds = 0
    n_runs = int(run.max()) if n else 0
    bent = np.full(n_runs + 1, np.inf)  # stretch → its stray when bend points last went in (inf: none)
    ctrl = np.zeros((0, 3, 2))
    c = np.zeros((0, 2))
    lam = np.zeros(0)
    t = np.zeros(0)
    empty = np.zeros(0, dtype=np.int64)
    ran_out = True
    for r_ in range(1, max_rounds + 1):
        rounds = r_
        ok, ctrl, c, lam, t, spent, dm, off = _cold_fit(where, idx, closed, pts, normals, cfg)
        if not ok:
            return BAILED, empty, where, d, ctrl, c, lam, t, rounds, steps
        steps += spent
        worst_all = _checked_max(dm, check)
        if quick and worst_all <= tolerance:
            d = dm
            ran_out = False
            break
        if worst_all <= nudge_start * tolerance:
            ok, where, ctrl, c, lam, t, dm, off, spent = _nudge(
                pts, normals, where, idx, closed, ctrl, c, lam, t, runtime_int(1), np.inf, check, dm, off, reach, gain, most, cfg
            )  # fmt: skip
            if not ok:
                return BAILED, empty, where, d, ctrl, c, lam, t, rounds, steps
            steps += spent
        d = dm
        d_check = d * check
        count = idx.shape[0]
        n_spans = count if closed else count - 1
        added = np.zeros(n, dtype=np.bool_)
        any_added = False
        bend = np.full(n_spans, -1, dtype=np.int64)  # span → the stretch whose stray it is to take
        stray_v = np.zeros(n_runs + 1)
        stray_s = np.zeros(n_runs + 1, dtype=np.int64)
        stray_in = np.zeros(n_runs + 1, dtype=np.bool_)
        for k in range(n_spans):
            a = idx[k]
            b = idx[k + 1] if k + 1 < count else idx[0] + n
            size = b - a - 1
            if size < 1:
                continue
            span = np.empty(size, dtype=np.int64)
            for j in range(size):
                span[j] = (a + 1 + j) % n
            worst = _argmax(d_check, span, 0, size)
            w_s = span[worst]
            if d_check[w_s] <= tolerance:
                continue
            if run[w_s]:
                r = run[w_s]
                if d_check[w_s] > (stray_v[r] if stray_in[r] else 0.0):
                    stray_v[r] = d_check[w_s]
                    stray_s[r] = w_s
                    stray_in[r] = True
                bent_here = False
                for j in range(size):
                    if not straight[span[j]]:
                        bent_here = True
                        break
                if bent_here:
                    bend[k] = r
                else:
                    if closed:
                        bend[(k - 1) % n_spans] = r
                        bend[(k + 1) % n_spans] = r
                    else:
                        if k - 1 >= 0:
                            bend[k - 1] = r
                        if k + 1 < n_spans:
                            bend[k + 1] = r
                continue
            lo, hi = max(0, worst - snap), min(size, worst + snap + 1)
            added[span[lo + _argmax(sharpness, span, lo, hi)]] = True
            any_added = True
        # stretches whose stray grew after the last bend points get their point on the line
        stalled = np.zeros(n_runs + 1, dtype=np.bool_)
        for r in range(1, n_runs + 1):
            if stray_in[r] and stray_v[r] > bend_progress * bent[r]:
                stalled[r] = True
                added[stray_s[r]] = True
                any_added = True
        for r in range(n_runs + 1):
            bent[r] = stray_v[r] if stray_in[r] and not stalled[r] else np.inf
        margin = 4 * snap
        for k in range(n_spans):
            if bend[k] < 0 or stalled[bend[k]]:
                continue
            a = idx[k]
            b = idx[k + 1] if k + 1 < count else idx[0] + n
            size = b - a - 1
            best_j = -1
            for j in range(margin, size - margin):
                s = (a + 1 + j) % n
                if straight[s]:
                    continue
                if best_j < 0 or sharpness[s] > sharpness[best_j] or (
                    np.isnan(sharpness[s]) and not np.isnan(sharpness[best_j])
                ):
                    best_j = s
            if best_j >= 0:
                added[best_j] = True
                any_added = True
        if not any_added and _checked_max(d, check) > tolerance:
            worst_s = 0
            for j in range(1, n):
                if d_check[j] > d_check[worst_s] or (np.isnan(d_check[j]) and not np.isnan(d_check[worst_s])):
                    worst_s = j
            inside = False
            for j in range(count):
                if idx[j] == worst_s:
                    inside = True
            if not inside:
                added[worst_s] = True
                any_added = True
        if not any_added:
            ran_out = False
            break
        for j in range(count):
            added[idx[j]] = True
        idx = np.flatnonzero(added).astype(np.int64)
    if ran_out:
        # the rounds ran out with points just inserted: fit them and measure that curve
        ok, ctrl, c, lam, t, spent, d, _ = _cold_fit(where, idx, closed, pts, normals, cfg)
        if not ok:
            return BAILED, empty, where, d, ctrl, c, lam, t, rounds, steps
        steps += spent
    if line_mean >= 0.0 and _checked_max(d, check) <= tolerance:
        ok, idx, ctrl, c, lam, t, d, spent = _off_the_lines(pts, normals, where, idx, closed, tolerance, check,
                                                            straight, line_mean, ctrl, c, lam, t, d, cfg)  # fmt: skip
        if not ok:
            return BAILED, empty, where, d, ctrl, c, lam, t, rounds, steps
        steps += spent
    if _checked_max(d, check) <= tolerance:
        dm, off = _measure(ctrl, closed, idx, pts, normals)
        ok, where, ctrl, c, lam, t, d, off, spent = _nudge(
            pts, normals, where, idx, closed, ctrl, c, lam, t, nudge_final, tolerance, check, dm, off, reach,
            gain, most, cfg,
        )  # fmt: skip
        if not ok:
            return BAILED, empty, where, d, ctrl, c, lam, t, rounds, steps
        steps += spent
    return DONE, idx, where, d, ctrl, c, lam, t, rounds, steps


def config() -> FloatArray:
    """refit_kappa's options as :func:`refine` takes them (``cfg``)."""
    from solver.fitting import _REFIT_OPTIONS, WARM_BUDGET

    o = _REFIT_OPTIONS
    return np.array([o.merge_tolerance, o.collinear_tolerance, o.warmup, o.switch, o.newton_attempt, o.halvings,
                     o.tolerance, o.residual_tolerance, o.max_iterations, WARM_BUDGET], dtype=np.float64)  # fmt: skip


