"""The local/global skeleton shared by every κ-family: plain iteration, then Newton.

A family is a set of compiled primitives (see :mod:`solver.kappa` for the contract):
``basis(t)``, ``local_parameter(q0, p, q1)``, ``join_areas``/``join_ratio`` for the plain
local steps of [YAN21, Algorithm 1], and ``point_rows``/``join_row`` for the residuals
and Jacobians of the coupled system, reached through the ``fam_*`` dispatchers below (a
new family adds one branch to each). The loop, the convergence test, the open/closed
handling, the active set on t and the linear solves live here once.

Unknowns, per interior point k (0-based, n of them): the middle control point c_k, the
ratio λ_k of the join between segment k and k+1, and the parameter t_k of P_k on its
segment. Open curves fix c_{−1} = P_0, λ_{−1} = 0, c_n = P_{n+1} and λ_{n−1} = 1
(../shared/DESIGN.md §3.4); closed curves index cyclically.

Solve strategy (derived here; ``docs/derivations/kappa-newton.md``)
--------------------------------------------------------------------
1. A few plain iterations of Algorithm 1 (t by eq. 5.7, λ by eq. 5.13, c by the
   tridiagonal system 5.15/5.16): cheap and globally well behaved, they bring the
   iterate into Newton's basin.
2. Semismooth Newton on all conditions together. The vertex condition is written as
   t_k = clip(t̃_k, 0, 1), t̃_k the vertex parameter: where t̃_k leaves [0, 1] the bound
   is active (a boundary solution, DESIGN.md §3.9) and the row becomes t_k = 0 or 1, so
   boundary solutions converge quadratically instead of crawling. t is eliminated per
   point, which leaves a banded system in (c_k, λ_k) (closed curves are interleaved,
   0, n−1, 1, n−2, …, to turn the cyclic band into an ordinary one); a backtracking line
   search on the residual keeps λ in (0, 1). A failed Newton step falls back to plain
   iterations.
3. Stop when the scale-relative changes of c, λ and t of one step are all below
   ``tol`` and the residual is below ``res_tol``, or after ``max_iter`` steps. Changes are
   measured as the displacement they cause in the unit box: |δc|, |δλ_k|·|c_{k+1} − c_k|
   (the join slides along its edge) and |δt_k|·|c_{k+1} − c_{k−1}| (the point slides along
   its segment, bounded by the hull's chord). A bare parameter change on a segment 1e-6 of
   the box long is no change of the curve, and ill-conditioning would keep it above 1e-12.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver import bases, generic, kappa, rational
from solver.jit import runtime_bool
from solver.points import FloatArray
from solver.tridiagonal import band_factor_solve, solve_cyclic_tridiagonal, solve_tridiagonal

#: Family codes: the primitives :func:`fam_point` and its siblings dispatch to. (Numba can
#: take compiled functions as arguments, but its on-disk cache then keys on dispatcher
#: objects and breaks when a module is imported twice; an integer dispatch caches cleanly.)
KAPPA = 0

#: Status codes returned by :func:`solve`.
CONVERGED = 0
MAX_ITERATIONS = 1
NON_FINITE = 2
#: Stopped before ``max_iter`` at a fixed point of the plain step that is no solution, every
#: Newton attempt from it failed (and its kicks spent: ``KICKS``); more steps would not move it.
STALLED = 3

#: Line search: sufficient-decrease constant (the number of halvings is an argument).
ARMIJO = 1e-4
#: Near the solution the residual of sliver segments (a sharp turn at a point makes its
#: segment ~1e-7 of the box) sits at its rounding floor, where no step can show a decrease:
#: below ``NEAR`` a full Newton step is taken if it grows the residual by at most
#: ``NOISE_GROWTH``; convergence is then judged by the step size alone.
NEAR = 1e-8
NOISE_GROWTH = 10.0
#: Newton attempts cycle through rules for when a bound of t becomes active: once t_k is
#: within the zone of it and its vertex lies beyond. A wide zone (0.2) finds boundary
#: solutions that the plain iteration approaches at a crawl; no zone (1.0) activates on the
#: vertex alone; a narrow one (0.01) is safe when the solution is interior but an
#: intermediate vertex strays. Measured on the bench and 250 random inputs, this order
#: needs 25% fewer steps than alternating 0.01 and 1.0. A failed attempt is undone.
#: Where the plain iteration reaches a fixed point (a step below the tolerance) that is no
#: solution (its merit above the residual tolerance), further plain steps cannot move it:
#: the next attempt starts at once, and once an attempt in each zone has failed from there
#: the solve ends unconverged (for the caller's fallbacks) instead of running plain steps to
#: ``max_iter``. A 30-point closed εκ-curve (trigonometric basis, a = 0.75) of the wobbly
#: loop's centreline sat at such a point with merit 0.48 from step ~170 and ran 4,962 plain
#: steps to its 5,000 (1.1 s) before its fallback solved it: that vectorize 1.4 → 0.22 s.
#: Attempts from the same fixed point differ only by rounding-level moves, yet their outcome
#: is that sensitive: with more of them (session 17, 247 reference and random shapes,
#: trigonometric a = 0.55, where 138 have no solution) 2 / 10 / 15 of the old 30
#: curvature-minimum answers became unconverged ones with unlimited / 12 / 3 attempts, in
#: 142 / 39 / 32 s (the old schedule: 110 s). The rest of that corpus came out the same bit
#: for bit, and so did the samples' vectorizes (every family, outline and centreline) but
#: six with the same segment counts: κ simplify of the horse's centreline and the
#: junctions' outline (one warm refit 3e-14 apart steered later choices), and trigonometric
#: centrelines (wobbly loop 1.7 → 0.22 s, with simplify 1.9 → 0.65; star 0.33 → 0.22, with
#: simplify 2.0 → 0.7); the learned model rebuilds identically.
ZONES = (0.2, 1.0, 0.01)
#: Such a fixed point is often a join that has landed on its point: t_k is within rounding
#: of a bound while its segment's vertex lies well inside (eq. 5.7 gives t = 0 or 1 whatever
#: the segment's shape there), which the plain steps cannot leave. Where a failed attempt
#: leaves the plain steps crawling (their last change below KICK_CRAWL) with a point within
#: KICK_EARLY of a bound and more than KICK_MISS from its vertex, or where every zone's
#: attempt has failed from a fixed point, those points start afresh (a cold start's unknowns
#: for them, :func:`restart_misses`), and the plain steps run KICK_WARMUP steps and on until
#: they change the unknowns by less than KICK_SWITCH before the next attempt, at most KICKS
#: times a solve; after that, a fixed point ends it as STALLED. A closed 33-point centreline of
#: the wobbly loop (``tests/solver/test_fit.py``, JOIN_ON_POINT) stopped at one after 2,479
#: steps unconverged; now 589, converged. Session 42, the samples' vectorizes (outline and
#: centreline, κ at 1 and 0.4 px and with simplify, εκ-trig, rational: 40 runs) 129,627 →
#: 126,551 steps, the same SVG but the horse's κ centreline (55 segments either way); 300
#: cold random and design curves and the reference shapes the same bit for bit. Kicking
#: without the crawl condition: 118,677 steps, but 19 SVGs changed and the wobbly loop's
#: outline 1,760 → 5,683 steps; only where every zone has failed: the 33-point curve 2,496
#: steps.
KICKS = 2
KICK_MISS = 1e-3
KICK_WARMUP = 3
KICK_SWITCH = 0.05
KICK_EARLY = 1e-6
KICK_CRAWL = 1e-6
#: Newton steps of an attempt after which its active set is frozen, and the slack of the
#: complementarity check made once a frozen attempt has converged.
FREEZE_AFTER = 8
KKT_SLACK = 1e-9
#: A frozen attempt whose merit is below EARLY_RELEASE frees its active points whose vertex
#: has come back inside [0, 1] then, not only once converged: the 20-point load curve's
#: attempt froze two such points, and freeing them at 1e-9 instead of at convergence saves 2
#: of its 32 steps (the captured vectorize sets: −14 and −32 steps; nothing else changed).
EARLY_RELEASE = 1e-9
#: The first RELAXED_STEPS Newton steps of an attempt are taken whole (a watchdog) while the
#: merit is below RELAX_BELOW, or below RELAX_WARM_BELOW in a warm start's later attempts:
#: the line search rejects the full step near boundary solutions, where a point's segment
#: degenerates (λ → 0 or 1, its triangle's area → 0) and the merit is strongly nonlinear
#: along a step that is nevertheless aimed at the solution; from there it crawled at 1/32 of
#: the step. An attempt that does not converge is undone as before. Far from the solution
#: (cold starts, merit ~1) whole steps go astray: the 20-point load curve took 99 steps
#: instead of 32 when they were allowed there. Measured against the old kernel:
#: - the 1,188 κ solves of a wobbly-outline vectorize with simplify: 129,850 → 81,511 steps,
#:   kernel time 1.72 → 1.07 s, warm solves over their 400-step budget 109 → 0;
#: - the 6,186 of the horse, junction and circle samples (outline and centreline, simplify):
#:   56,287 → 45,709 steps, 404 → 316 ms, 24 → 21 over budget;
#: - one point of the load curve dragged 60 times by 0.05 / 2 px: median 8 → 4 / 25 → 7
#:   steps; all 20 points moved by 0.5 px at once, 40 times: 9,248 → 9,892 steps (worse);
#: - clamped rational design curves n = 10 and 50: 3,106 → 1,566 steps.
#: RELAX_WARM_BELOW 0.3 left 73 of the wobbly solves over budget and ∞ cost 40% more time
#: there: the value is a measured compromise, not a derived one.
#: κ: an attempt whose line search fails after it has reached a merit below RETRY_BELOW goes
#: back to its best iterate and goes on from there, with a fresh step budget and that
#: iterate's active set frozen (checked once converged, as after FREEZE_AFTER), at most
#: RETRIES times before it is undone. Near boundary solutions a step that changes the
#: active set can take the merit from 1e-4 to ~1, the next step then finds no decrease, and
#: the attempt was undone for twice as many plain steps: dense samplings of smooth curves
#: (half their points at a bound of t) crawled there for thousands of steps. Session 20, a
#: 275-input corpus (reference shapes, 150 random closed and open curves, 3- and 5-lobed
#: closed curves and open waves of 20–1,000 points): 92,441 → 83,355 steps, 12 → 11 at
#: max_iterations; 10 inputs faster by 9,199 steps (a 300-point 3-lobed curve 4,113 →
#: 1,042, a 200-point open wave 4,136 → 1,061, the 5-lobed 300-point curve now converges),
#: 26 slower by 113 in all (a retry that fails too), the 20-point load curve unchanged
#: (30), solutions equal to 6e-13. RETRIES = 2: 83,394. The other families are left out:
#: εκ (trigonometric) gained nothing on the same corpus and lost 509 steps; clamped rational
#: weights gained 2.3% (15 inputs faster by 7,809 steps, 129 slower by 941), not pursued.
RETRY_BELOW = 1e-1
RETRIES = 1
#: κ: a failed attempt whose best iterate reached a merit below KEEP_BELOW and below the
#: merit of the iterate it started from (every t free) hands that best iterate to the plain
#: steps before the next attempt, instead of the iterate it started from; not one below the
#: residual tolerance, which is a solution under an active set the attempt then rejected (a
#: point at a minimum of |κ|): plain steps from there stood still at it, and the solve ended
#: unconverged (three refits of syn_sketch_junctions' outline at 0.4 px and with simplify;
#: now 57, 301 and 50 steps, as 57, 301 and 39 without a kept iterate). Traced outlines'
#: pieces (their points at curvature maxima of a noisy trace, several at a bound of t) made
#: three attempts fail in a row, each undone, so that the fourth started after 59 plain steps
#: (3 + 8 + 16 + 32) and converged in a few Newton steps from there. Session 26, cold and warm
#: refits of the samples' vectorizes (282: sk_horse, junctions, wobbly loop, outline and
#: centreline) and 250 cold design curves, random points and reference shapes: 28,099 → 18,825
#: steps, the largest 2,102 → 704, none unconverged either way (72 solves took fewer steps,
#: 34 more; the solutions agree to 4e-11 of the points' units); 600 refits of fuzz sketches
#: 2,735 → 2,769 (5 differ). Variants (without the residual floor): the best kept below 1.0
#: alone 19,564 steps; below 3.0 alone, one solve did not converge. The other families undo
#: as before (not measured there).
KEEP_BELOW = 1.5
#: Flat vertex rows (automatic rational weights and the other non-κ families): where
#: |h′| and |h| are both below FLAT × the row's scale, |κ| is all but constant along the
#: segment (automatic weights drive segments towards circular arcs, at which h ≡ 0), so the
#: vertex estimate t − h/h′ lands anywhere and eliminating t_k by the vertex row divides
#: by ~0. Such a point is not put at a bound of t on its estimate, and t_k is eliminated by
#: the interpolation row steepest in t instead, the vertex row (over its scale) joining the
#: band. Before, bounds activated on those estimates threw nearly converged iterates away
#: and each Newton attempt failed until the plain iteration had converged alone: clamped
#: weights on 60 random closed stars took median 1,041 iterations (p90 4,118), now 144, and
#: 200 seeded stars 452,773 in all, now 86,878 (``tests/solver/test_families.py``). κ keeps
#: its own rows (its vertex is exact; its outputs are unchanged bit for bit).
FLAT = 1e-3
#: The rounding floor: Newton steps whose merit stays below FLOOR_MERIT (every residual
#: below 1e-8) FLOOR_STEPS times in a row, with the active set unchanged, end the solve as
#: converged even if they still move the unknowns by more than the tolerance. Quadratic
#: convergence from there takes one step to the tolerance, so only a solution that rounding
#: cannot pin down gets here: near-straight segments, whose vertex parameter t̃ = t − B/|d|²
#: divides rounding errors of the control polygon by |d|² (points within 1e-7 of a line:
#: steps of 1e-10–1e-8 at a merit of 1e-20 forever, which used to run every attempt to its
#: end and the solve to ``max_iterations``). ``solve`` returns the last change, which says so.
FLOOR_MERIT = 1e-16
FLOOR_STEPS = 4
RELAXED_STEPS = 5
RELAX_BELOW = 1e-3
RELAX_WARM_BELOW = 1.0
#: Per-variable trust region of a Newton step: the fraction of the distance to λ ∈ {0, 1}
#: a λ may cover, the largest change of t, and of c_k relative to its longer edge.
TO_BOUNDARY = 0.95
MAX_DT = 0.25
MAX_DC = 0.5


@njit(cache=True, inline="always", error_model="numpy")
def fam_weight(family: int, mode: int, sk: float, mu: float, q0x: float, q0y: float, cx: float, cy: float,
               q2x: float, q2y: float) -> float:  # fmt: skip
    """The shape parameter of a segment: ``sk`` as given, or a rational weight from its geometry."""
    if family != bases.RATIONAL or mode == rational.FIXED:
        return sk
    return rational.weight(mode, mu, q0x - cx, q0y - cy, q2x - cx, q2y - cy)[0]


@njit(cache=True, inline="always", error_model="numpy")
def fam_basis(family: int, t: float, sk: float, buf: np.ndarray) -> tuple[float, float, float]:
    """Interpolation weights of the family (dispatch; one branch per family)."""
    if family == KAPPA:
        return kappa.basis(t)
    bases.series(family, t, sk, buf)
    return buf[0, 0], buf[1, 0], buf[2, 0]


@njit(cache=True, inline="always", error_model="numpy")
def fam_local(
    family: int, sk: float, q0x: float, q0y: float, px: float, py: float, q1x: float, q1y: float, guess: float
) -> float:
    """Plain local step for t_k, starting from ``guess``."""
    if family == KAPPA:
        return kappa.local_parameter(q0x, q0y, px, py, q1x, q1y, guess)
    return generic.local_parameter(family, sk, q0x, q0y, px, py, q1x, q1y, guess)


@njit(cache=True, inline="always", error_model="numpy")
def fam_areas(family: int, cm, c0, cp, cpp) -> tuple[float, float]:
    """Plain local step for λ_k, first half: the triangle measures."""
    return kappa.join_areas(cm, c0, cp, cpp)


@njit(cache=True, inline="always", error_model="numpy")
def fam_factor(family: int, sk: float, at_end: bool, buf: np.ndarray) -> float:
    """End factor of a segment (:func:`solver.bases.end_factor`); 1 for κ (a common 1/2 dropped)."""
    if family == KAPPA:
        return 1.0
    return 2.0 * bases.end_factor(family, sk, at_end, buf)


@njit(cache=True, inline="always", error_model="numpy")
def fam_ratio(family: int, s0: float, s1: float, lm: float, lp: float, fe: float, fs: float) -> float:
    """Plain local step for λ_k, second half."""
    return kappa.join_ratio(s0, s1, lm, lp, fe, fs)


@njit(cache=True, inline="always", error_model="numpy")
def fam_point(family: int, mode: int, sk: float, mu: float, cm, c0, cp, lm, l0, t, p, res, jac,
              jac_t) -> tuple[float, float]:  # fmt: skip
    """Point rows: residual, Jacobian, vertex parameter and scale."""
    if family == KAPPA:
        return kappa.point_rows(cm, c0, cp, lm, l0, t, p, res, jac, jac_t)
    if family == bases.RATIONAL and mode != rational.FIXED:
        return rational.point_rows_auto(mode, mu, cm, c0, cp, lm, l0, t, p, res, jac, jac_t)
    return generic.point_rows(family, sk, cm, c0, cp, lm, l0, t, p, res, jac, jac_t)


@njit(cache=True, inline="always", error_model="numpy")
def fam_join(family: int, mode: int, s0: float, s1: float, mu0: float, mu1: float, cm, c0, cp, cpp,
             lm, l0, lp, jac, buf) -> tuple[float, float]:  # fmt: skip
    """Join row: residual, Jacobian and scale."""
    if family == KAPPA:
        return kappa.join_row(cm, c0, cp, cpp, lm, l0, lp, 1.0, 1.0, jac)
    if family == bases.RATIONAL and mode != rational.FIXED:
        return rational.join_row_auto(mode, mu0, mu1, cm, c0, cp, cpp, lm, l0, lp, jac)
    fe = fam_factor(family, s0, True, buf)
    fs = fam_factor(family, s1, False, buf)
    return kappa.join_row(cm, c0, cp, cpp, lm, l0, lp, fe, fs, jac)


@njit(cache=True, inline="always", error_model="numpy")
def fam_point_residual(family: int, mode: int, sk: float, mu: float, cm, c0, cp, lm, l0, t, p, res, jac,
                       jac_t) -> float:  # fmt: skip
    """Point rows' residual and scale alone (the merit's need): κ and fixed shapes skip the Jacobian."""
    if family == KAPPA:
        return kappa.point_residual(cm, c0, cp, lm, l0, t, p, res)
    if family == bases.RATIONAL and mode != rational.FIXED:
        return rational.point_residual_auto(mode, mu, cm, c0, cp, lm, l0, t, p, res)
    return generic.point_residual(family, sk, cm, c0, cp, lm, l0, t, p, res)


@njit(cache=True, inline="always", error_model="numpy")
def fam_join_residual(family: int, mode: int, s0: float, s1: float, mu0: float, mu1: float, cm, c0, cp, cpp,
                      lm, l0, lp, jac, buf) -> tuple[float, float]:  # fmt: skip
    """Join row's residual and scale alone (the merit's need)."""
    if family == KAPPA:
        return kappa.join_residual(cm, c0, cp, cpp, lm, l0, lp, 1.0, 1.0)
    if family == bases.RATIONAL and mode != rational.FIXED:
        return rational.join_residual_auto(mode, mu0, mu1, cm, c0, cp, cpp, lm, l0, lp)
    fe = fam_factor(family, s0, True, buf)
    fs = fam_factor(family, s1, False, buf)
    return kappa.join_residual(cm, c0, cp, cpp, lm, l0, lp, fe, fs)


@njit(cache=True, inline="always", error_model="numpy")
def workspace() -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Scratch arrays of the primitives.

    A point residual (3), its Jacobian (3, 9) and t-column (3), a join row's Jacobian (12)
    and a basis series (3, 5).
    """
    return np.empty(3), np.empty((3, 9)), np.empty(3), np.empty(12), np.empty((3, 5))


@njit(cache=True, error_model="numpy")
def pad(points: FloatArray, c: FloatArray, lam: FloatArray, closed: bool) -> tuple[FloatArray, FloatArray]:
    """Padded middles ``cp[j] = c_{j−1}`` (j = 0 … n+2) and ratios ``lp[j] = λ_{j−1}`` (j = 0 … n+1)."""
    n = c.shape[0]
    cp = np.empty((n + 3, 2))
    lp = np.empty(n + 2)
    for j in range(n + 3):
        b = j - 1
        if closed:
            cp[j] = c[b % n]
        elif b < 0:
            cp[j] = points[0]
        elif b >= n:
            cp[j] = points[points.shape[0] - 1]
        else:
            cp[j] = c[b]
    for j in range(n + 2):
        b = j - 1
        if closed:
            lp[j] = lam[b % n]
        elif b < 0:
            lp[j] = 0.0
        elif b >= n:
            lp[j] = 1.0
        else:
            lp[j] = lam[b]
    return cp, lp


@njit(cache=True, error_model="numpy")
def plain_step(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray,
) -> float:  # fmt: skip
    """One iteration of [YAN21, Algorithm 1] (Algorithm 2 for rational weights) in place.

    Automatic rational weights are updated first from the current segments (into
    ``shape``), then t, λ and c as for κ. Returns the largest change of c, λ, t.
    """
    n = c.shape[0]
    off = 0 if closed else 1
    change = 0.0
    buf = np.empty((3, 5))
    cp, lp = pad(points, c, lam, closed)
    for k in range(n):
        lm = lp[k]
        l0 = lp[k + 1]
        q0x = (1.0 - lm) * cp[k, 0] + lm * cp[k + 1, 0]
        q0y = (1.0 - lm) * cp[k, 1] + lm * cp[k + 1, 1]
        q1x = (1.0 - l0) * cp[k + 1, 0] + l0 * cp[k + 2, 0]
        q1y = (1.0 - l0) * cp[k + 1, 1] + l0 * cp[k + 2, 1]
        shape[k] = fam_weight(family, mode, shape[k], mu[k], q0x, q0y, cp[k + 1, 0], cp[k + 1, 1], q1x, q1y)
        p = points[k + off]
        tk = fam_local(family, shape[k], q0x, q0y, p[0], p[1], q1x, q1y, t[k])
        change = max(change, abs(tk - t[k]) * np.hypot(q1x - q0x, q1y - q0y))
        t[k] = tk
    new_lam = lam.copy()
    last = n if closed else n - 1
    for k in range(last):
        s0, s1 = fam_areas(family, cp[k], cp[k + 1], cp[k + 2], cp[k + 3])
        fe = fam_factor(family, shape[k], True, buf)
        fs = fam_factor(family, shape[(k + 1) % n], False, buf)
        new_lam[k] = fam_ratio(family, s0, s1, lp[k], lp[k + 2], fe, fs)
    for k in range(n):
        edge = np.hypot(cp[k + 2, 0] - cp[k + 1, 0], cp[k + 2, 1] - cp[k + 1, 1])
        change = max(change, abs(new_lam[k] - lam[k]) * edge)
        lam[k] = new_lam[k]
    lower = np.empty(n)
    diag = np.empty(n)
    upper = np.empty(n)
    rhs = np.empty((n, 2))
    for k in range(n):
        lm = lam[k - 1] if (closed or k > 0) else 0.0
        l0 = lam[k]
        a, b, e = fam_basis(family, t[k], shape[k], buf)
        lower[k] = a * (1.0 - lm)
        diag[k] = a * lm + b + e * (1.0 - l0)
        upper[k] = e * l0
        rhs[k] = points[k + off]
    if closed:
        new_c = solve_cyclic_tridiagonal(lower, diag, upper, rhs)
    else:
        rhs[0] -= lower[0] * points[0]
        rhs[n - 1] -= upper[n - 1] * points[points.shape[0] - 1]
        new_c = solve_tridiagonal(lower, diag, upper, rhs)
    for k in range(n):
        change = max(change, abs(new_c[k, 0] - c[k, 0]), abs(new_c[k, 1] - c[k, 1]))
        c[k] = new_c[k]
    return change


@njit(cache=True, error_model="numpy")
def block_positions(n: int, closed: bool) -> np.ndarray:
    """Band position of each block: identity when open, 0, n−1, 1, n−2, … when closed."""
    pos = np.empty(n, dtype=np.int64)
    if not closed:
        for k in range(n):
            pos[k] = k
        return pos
    lo = 0
    hi = n - 1
    i = 0
    while lo <= hi:
        pos[lo] = i
        i += 1
        if hi != lo:
            pos[hi] = i
            i += 1
        lo += 1
        hi -= 1
    return pos


@njit(cache=True, error_model="numpy")
def merit(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray, active: np.ndarray,
) -> float:  # fmt: skip
    """Squared residual norm of the coupled conditions.

    Interpolation rows in unit-box units, free vertex rows as the cosine B/scale (see
    ``point_rows``), active ones as t − bound, join rows made dimensionless.

    ``active`` fixes the form of each vertex row during one line search: 0 free,
    −1 at t = 0, +1 at t = 1.
    """
    n = c.shape[0]
    off = 0 if closed else 1
    cp, lp = pad(points, c, lam, closed)
    res, jac, jac_t, jrow, buf = workspace()
    total = 0.0
    for k in range(n):
        scale = fam_point_residual(
            family, mode, shape[k], mu[k], cp[k], cp[k + 1], cp[k + 2], lp[k], lp[k + 1], t[k],
            points[k + off], res, jac, jac_t,
        )  # fmt: skip
        total += res[0] * res[0] + res[1] * res[1]
        if active[k] == 0:
            phi = res[2] / scale if scale > 0.0 else 0.0
        elif active[k] < 0:
            phi = t[k]
        else:
            phi = t[k] - 1.0
        total += phi * phi
    last = n if closed else n - 1
    for k in range(last):
        k1 = (k + 1) % n
        r, s = fam_join_residual(family, mode, shape[k], shape[k1], mu[k], mu[k1], cp[k], cp[k + 1], cp[k + 2],
                                 cp[k + 3], lp[k], lp[k + 1], lp[k + 2], jrow, buf)  # fmt: skip
        r = r / s if s > 0.0 else r
        total += r * r
    return total


@njit(cache=True, error_model="numpy")
def dense_system(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray, vscale: FloatArray, jscale: FloatArray,
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """All conditions as one residual vector F(x) and its Jacobian, x = (c_k, λ_k, t_k) per point.

    The vertex rows are t_k − clip(t_k − s_k·h_k, 0, 1) with a fixed s_k = ``vscale[k]``: zero
    where h_k = 0 inside, and at a bound exactly when |κ| falls from it into the segment (the
    complementarity form of the boundary solutions); join rows are scaled by the fixed
    ``jscale``. With fixed scales every row's Jacobian is exact, as least squares needs. For the
    fallback of automatic rational weights; dense, for the sizes it is used at.
    """
    n = c.shape[0]
    off = 0 if closed else 1
    cp, lp = pad(points, c, lam, closed)
    res, jac, jac_t, jrow, buf = workspace()
    rows = 4 * n
    f = np.zeros(rows)
    jm = np.zeros((rows, rows))
    for k in range(n):
        vertex, _ = fam_point(family, mode, shape[k], mu[k], cp[k], cp[k + 1], cp[k + 2], lp[k], lp[k + 1], t[k],
                              points[k + off], res, jac, jac_t)  # fmt: skip
        r0 = 4 * k
        for i in range(2):
            f[r0 + i] = res[i]
            jm[r0 + i, 4 * k + 3] = jac_t[i]
        moved = t[k] - vscale[k] * res[2]
        inside = 0.0 < moved < 1.0
        f[r0 + 2] = t[k] - min(1.0, max(0.0, moved))
        jm[r0 + 2, 4 * k + 3] = vscale[k] * jac_t[2] if inside else 1.0
        for blk in range(3):
            b = k - 1 + blk
            if not closed and (b < 0 or b >= n):
                continue
            col = 4 * (b % n)
            for loc in range(3):
                for i in range(2):
                    jm[r0 + i, col + loc] += jac[i, 3 * blk + loc]
                if inside:
                    jm[r0 + 2, col + loc] += vscale[k] * jac[2, 3 * blk + loc]
    last = n if closed else n - 1
    for k in range(last):
        k1 = (k + 1) % n
        rv, scale = fam_join(family, mode, shape[k], shape[k1], mu[k], mu[k1], cp[k], cp[k + 1], cp[k + 2],
                             cp[k + 3], lp[k], lp[k + 1], lp[k + 2], jrow, buf)  # fmt: skip
        w = jscale[k]
        row = 4 * k + 3
        f[row] = rv * w
        for blk in range(4):
            b = k - 1 + blk
            if not closed and (b < 0 or b >= n):
                continue
            col = 4 * (b % n)
            for loc in range(3):
                jm[row, col + loc] += jrow[3 * blk + loc] * w
    if not closed:
        row = 4 * (n - 1) + 3
        f[row] = lam[n - 1] - 1.0
        jm[row, 4 * (n - 1) + 2] = 1.0
    return f, jm


@njit(cache=True, error_model="numpy")
def row_scales(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray,
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """Fixed row scales for :func:`dense_system` at the iterate: 1/h′ (or 1/scale²) and 1/scale."""
    n = c.shape[0]
    off = 0 if closed else 1
    cp, lp = pad(points, c, lam, closed)
    res, jac, jac_t, jrow, buf = workspace()
    vs = np.ones(n)
    js = np.ones(n)
    for k in range(n):
        _, scale = fam_point(family, mode, shape[k], mu[k], cp[k], cp[k + 1], cp[k + 2], lp[k], lp[k + 1], t[k],
                             points[k + off], res, jac, jac_t)  # fmt: skip
        if jac_t[2] > 0.0:
            vs[k] = 1.0 / jac_t[2]
        elif scale > 0.0:
            vs[k] = 1.0 / (scale * scale)
        k1 = (k + 1) % n
        _, sc = fam_join(family, mode, shape[k], shape[k1], mu[k], mu[k1], cp[k], cp[k + 1], cp[k + 2], cp[k + 3],
                         lp[k], lp[k + 1], lp[k + 2], jrow, buf)  # fmt: skip
        js[k] = 1.0 / sc if sc > 0.0 else 1.0
    return vs, js


@njit(cache=True, error_model="numpy")
def vertex_misses(
    family: int, ctrl: FloatArray, t: FloatArray, p: FloatArray, shape: FloatArray
) -> FloatArray:
    """|t_k − clip(t̃_k, 0, 1)| per segment (Q₀, c, Q₂) = ``ctrl[k]``, t̃_k its vertex estimate."""
    m = ctrl.shape[0]
    out = np.empty(m)
    res, jac, jac_t, _, _ = workspace()
    for k in range(m):
        # λ = 0 and 1 make the point rows' joins the segment's own ends
        vt, _ = fam_point(family, 0, shape[k], 1.0, ctrl[k, 0], ctrl[k, 1], ctrl[k, 2], 0.0, 1.0, t[k],
                          p[k], res, jac, jac_t)  # fmt: skip
        out[k] = abs(t[k] - min(1.0, max(0.0, vt)))
    return out


@njit(cache=True, error_model="numpy")
def damped_normal(
    band: FloatArray, kl: int, ku: int, rhs: FloatArray, damping: float
) -> tuple[FloatArray, FloatArray]:
    """Levenberg–Marquardt system (JᵀJ + μI)δ = Jᵀ(−r) of a banded J, μ = ``damping``·|r|.

    Used where the solution is not isolated (co-circular input with automatic rational
    weights: every set of joins on the circle solves the system, so J is singular there).
    With μ proportional to the residual the step converges quadratically to the solution
    set under a local error bound (Yamashita & Fukushima, 2001). ``band`` holds J as
    :func:`solver.tridiagonal.band_factor_solve` expects it; the result has bandwidths
    kl + ku on both sides and the storage that solver needs.
    """
    nv = band.shape[0]
    w = kl + ku
    out = np.zeros((nv, 3 * w + 1))
    g = np.zeros((nv, 1))
    norm = 0.0
    for i in range(nv):
        norm += rhs[i, 0] * rhs[i, 0]
    mu = damping * np.sqrt(norm)
    for i in range(nv):
        lo = max(0, i - kl)
        hi = min(nv - 1, i + ku)
        for j in range(lo, hi + 1):
            a = band[i, j - i + kl]
            if a == 0.0:
                continue
            g[j, 0] += a * rhs[i, 0]
            for k in range(lo, hi + 1):
                b = band[i, k - i + kl]
                if b != 0.0:
                    out[j, k - j + w] += a * b
    for j in range(nv):
        out[j, w] += mu
    return out, g


@njit(cache=True, error_model="numpy")
def newton_system(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray, active: np.ndarray, zone: float, freeze: bool,
) -> tuple[FloatArray, FloatArray, int, int, np.ndarray, FloatArray, FloatArray, np.ndarray, bool]:  # fmt: skip
    """The Newton system of :func:`newton_step` in (c, λ), t eliminated per point.

    Returns the banded matrix (storage for :func:`solver.tridiagonal.band_factor_solve`),
    the right-hand side (the negated residuals), the bandwidths, each point's block
    position, the back-substitution ``δt_k = base[k] + coef[k]·δy`` of blocks k−1 … k+1,
    the active set on t chosen for the step and whether it differs from ``active``.
    """
    n = c.shape[0]
    off = 0 if closed else 1
    nv = 3 * n
    if closed:
        kl = min(14, nv - 1)
    else:
        kl = min(6, nv - 1)
    ku = kl
    band = np.zeros((nv, 2 * kl + ku + 1))
    rhs = np.zeros((nv, 1))
    pos = block_positions(n, closed)
    cp, lp = pad(points, c, lam, closed)
    res, jac, jac_t, jrow, buf = workspace()
    # back-substitution data for δt_k = base[k] + Σ coef[k, :]·δy(blocks k−1, k, k+1)
    base = np.zeros(n)
    coef = np.zeros((n, 9))
    new_active = np.zeros(n, dtype=np.int64)
    rows = np.empty((2, 9))
    r = np.empty(2)
    changed = False
    for k in range(n):
        vertex, scale = fam_point(
            family, mode, shape[k], mu[k], cp[k], cp[k + 1], cp[k + 2], lp[k], lp[k + 1], t[k],
            points[k + off], res, jac, jac_t,
        )  # fmt: skip
        flat = family != KAPPA and abs(jac_t[2]) < FLAT * scale and abs(res[2]) < FLAT * scale
        if freeze:
            new_active[k] = active[k]
        elif flat:
            pass  # |κ| nearly constant along the segment: its vertex estimate means nothing (FLAT)
        elif jac_t[2] <= 0.0 and (vertex < 0.0 or vertex > 1.0):
            # not a maximum of |κ| wherever t lies: only an end of the segment can be; an
            # end once chosen is kept (both ends are maxima, and flipping chatters)
            new_active[k] = active[k] if active[k] != 0 else (-1 if vertex < 0.0 else 1)
        elif vertex <= 0.0 and t[k] <= zone:
            new_active[k] = -1
        elif vertex >= 1.0 and t[k] >= 1.0 - zone:
            new_active[k] = 1
        if new_active[k] != active[k]:
            changed = True
        # the row that eliminates t_k (its pivot) and the two rows left for the band
        pivot, keep0, keep1 = 2, 0, 1
        if new_active[k] == 0 and flat and scale > 0.0 and max(abs(jac_t[0]), abs(jac_t[1])) > 0.0:
            # a flat vertex row cannot fix t_k (dividing by h′ ≈ 0 drowns the other rows in
            # rounding): t_k follows the curve through P_k instead, along the interpolation
            # row steepest in t, and the vertex row, made dimensionless, joins the band as a
            # condition on the polygon
            pivot = 0 if abs(jac_t[0]) >= abs(jac_t[1]) else 1
            keep0, keep1 = 1 - pivot, 2
        if new_active[k] == 0 and (pivot != 2 or jac_t[2] > 0.0):
            inv = 1.0 / jac_t[pivot]
            for j in range(9):
                coef[k, j] = -jac[pivot, j] * inv
            base[k] = -res[pivot] * inv
        else:
            bound = t[k] if jac_t[2] <= 0.0 and new_active[k] == 0 else (0.0 if new_active[k] < 0 else 1.0)
            base[k] = bound - t[k]
            for j in range(9):
                coef[k, j] = 0.0
        for i in range(2):
            src = keep0 if i == 0 else keep1
            w = 1.0 / scale if src == 2 else 1.0
            r[i] = (-res[src] - jac_t[src] * base[k]) * w
            for j in range(9):
                rows[i, j] = (jac[src, j] + jac_t[src] * coef[k, j]) * w
        rpos = 3 * pos[k]
        for i in range(2):
            rhs[rpos + i, 0] = r[i]
            for blk in range(3):
                b = k - 1 + blk
                if not closed and (b < 0 or b >= n):
                    continue
                bpos = 3 * pos[b % n]
                for loc in range(3):
                    v = rows[i, 3 * blk + loc]
                    if v != 0.0:
                        band[rpos + i, bpos + loc - (rpos + i) + kl] += v
    last = n if closed else n - 1
    for k in range(last):
        k1 = (k + 1) % n
        rv, scale = fam_join(family, mode, shape[k], shape[k1], mu[k], mu[k1], cp[k], cp[k + 1],
                             cp[k + 2], cp[k + 3], lp[k], lp[k + 1], lp[k + 2], jrow, buf)  # fmt: skip
        w = 1.0 / scale if scale > 0.0 else 1.0
        row = 3 * pos[k] + 2
        rhs[row, 0] = -rv * w
        for blk in range(4):
            b = k - 1 + blk
            if not closed and (b < 0 or b >= n):
                continue
            bpos = 3 * pos[b % n]
            for loc in range(3):
                v = jrow[3 * blk + loc] * w
                if v != 0.0:
                    band[row, bpos + loc - row + kl] += v
    if not closed:
        # λ_{n−1} = 1 is fixed for an open curve
        row = 3 * pos[n - 1] + 2
        band[row, kl] = 1.0
        rhs[row, 0] = 1.0 - lam[n - 1]
    return band, rhs, kl, ku, pos, base, coef, new_active, changed


@njit(cache=True, error_model="numpy")
def newton_step(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray, active: np.ndarray, halvings: int,
    zone: float, freeze: bool, damping: float, relax_below: float = 0.0, known: float = np.nan,
) -> tuple[bool, float, bool, float]:  # fmt: skip
    """One semismooth Newton step with backtracking, in place.

    When the merit is below ``relax_below`` the full step is taken whenever its merit is
    finite (see ``RELAXED_STEPS``). ``known``, if not NaN, is the merit of the iterate under
    ``active`` (the previous step's result): it is reused when the step keeps that active
    set, instead of being evaluated again.

    With ``freeze`` the active set is kept as it is (``active`` in): near the end of an
    attempt a set that still flips between steps chatters forever, so it is frozen and
    checked afterwards (:func:`release_violations`).

    Returns
    -------
    ok : bool
        False if the system was singular or no step decreased the residual (nothing moved).
    change : float
        Largest change of c, λ or t made by the step.
    active_changed : bool
        Whether the set of points at a bound of t changed.
    merit : float
        The merit of the iterate left in place under the returned ``active`` (the accepted
        step's, or the unchanged iterate's); NaN when the linear solve failed.
    """
    n = c.shape[0]
    band, rhs, kl, ku, pos, base, coef, new_active, changed = newton_system(
        family, mode, shape, mu, points, closed, c, lam, t, active, zone, freeze
    )
    cp, _ = pad(points, c, lam, closed)
    if damping > 0.0:
        band, rhs = damped_normal(band, kl, ku, rhs, damping)
        kl = ku = kl + ku
    if not band_factor_solve(band, kl, ku, rhs):
        return False, 0.0, changed, np.nan
    dy = rhs[:, 0]
    for v in dy:
        if not np.isfinite(v):
            return False, 0.0, changed, np.nan
    dc = np.empty((n, 2))
    dl = np.empty(n)
    dt = np.empty(n)
    for k in range(n):
        q = 3 * pos[k]
        dc[k, 0] = dy[q]
        dc[k, 1] = dy[q + 1]
        dl[k] = dy[q + 2]
    for k in range(n):
        s = base[k]
        for blk in range(3):
            b = k - 1 + blk
            if not closed and (b < 0 or b >= n):
                continue
            q = 3 * pos[b % n]
            for loc in range(3):
                s += coef[k, 3 * blk + loc] * dy[q + loc]
        dt[k] = s
    # per-variable trust region: far from the solution a few regions of a long curve can
    # ask for wild steps; clipping them locally keeps the rest of the step usable
    for k in range(n):
        if dl[k] < -TO_BOUNDARY * lam[k]:
            dl[k] = -TO_BOUNDARY * lam[k]
        elif dl[k] > TO_BOUNDARY * (1.0 - lam[k]) and (closed or k < n - 1):
            dl[k] = TO_BOUNDARY * (1.0 - lam[k])
        if dt[k] > MAX_DT:
            dt[k] = MAX_DT
        elif dt[k] < -MAX_DT:
            dt[k] = -MAX_DT
        edge = max(np.hypot(cp[k + 2, 0] - cp[k + 1, 0], cp[k + 2, 1] - cp[k + 1, 1]),
                   np.hypot(cp[k + 1, 0] - cp[k, 0], cp[k + 1, 1] - cp[k, 1]))  # fmt: skip
        size = np.hypot(dc[k, 0], dc[k, 1])
        if size > MAX_DC * edge:
            dc[k, 0] *= MAX_DC * edge / size
            dc[k, 1] *= MAX_DC * edge / size
    alpha = 1.0
    if changed or not np.isfinite(known):
        f0 = merit(family, mode, shape, mu, points, closed, c, lam, t, new_active)
    else:
        f0 = known
    c1 = np.empty_like(c)
    l1 = np.empty_like(lam)
    t1 = np.empty_like(t)
    for _ in range(halvings + 1):
        for k in range(n):
            c1[k, 0] = c[k, 0] + alpha * dc[k, 0]
            c1[k, 1] = c[k, 1] + alpha * dc[k, 1]
            l1[k] = lam[k] + alpha * dl[k]
            t1[k] = min(1.0, max(0.0, t[k] + alpha * dt[k]))
        f1 = merit(family, mode, shape, mu, points, closed, c1, l1, t1, new_active)
        noise = alpha == 1.0 and f0 < NEAR and f1 <= NOISE_GROWTH * f0
        if np.isfinite(f1) and (f0 < relax_below or f1 <= (1.0 - ARMIJO * alpha) * f0 or noise):
            change = 0.0
            for k in range(n):
                change = max(change, abs(c1[k, 0] - c[k, 0]), abs(c1[k, 1] - c[k, 1]))
                edge = np.hypot(cp[k + 2, 0] - cp[k + 1, 0], cp[k + 2, 1] - cp[k + 1, 1])
                chord = np.hypot(cp[k + 2, 0] - cp[k, 0], cp[k + 2, 1] - cp[k, 1])
                change = max(change, abs(l1[k] - lam[k]) * edge, abs(t1[k] - t[k]) * chord)
                c[k] = c1[k]
                lam[k] = l1[k]
                t[k] = t1[k]
                active[k] = new_active[k]
            return True, change, changed, f1
        alpha *= 0.5
    for k in range(n):
        active[k] = new_active[k]
    return False, 0.0, changed, f0


@njit(cache=True, error_model="numpy")
def point_sensitivity(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray, which: np.ndarray, dirs: FloatArray,
) -> tuple[bool, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """Derivatives of a converged solution (c, λ, t) by moves of its input points.

    Move j shifts interior point ``which[j]`` (0-based among the n unknowns' points: open
    curves' P_1 … P_n, closed curves' P_0 … P_{n−1}) along ``dirs[j]``. By the implicit
    function theorem the solution moves by dy = −J⁻¹ ∂F/∂P·δ, J the Newton matrix of
    :func:`newton_system` at the solution with its active set on t (:func:`infer_active`)
    held: only point k's interpolation rows A = c_k(t_k) − P_k contain P_k, so the
    right-hand side of move j is ``dirs[j]`` in those two rows. One factorisation serves
    every move. Returns ok (False when J is singular) and dc (q, n, 2), dλ (q, n), dt (q, n)
    per unit move.
    """
    n = c.shape[0]
    q = which.shape[0]
    active = np.zeros(n, dtype=np.int64)
    infer_active(family, mode, shape, mu, points, closed, c, lam, t, active)
    band, _, kl, ku, pos, _, coef, _, _ = newton_system(
        family, mode, shape, mu, points, closed, c, lam, t, active, 0.0, runtime_bool(True)
    )
    rhs = np.zeros((3 * n, q))
    for j in range(q):
        row = 3 * pos[which[j]]
        rhs[row, j] = dirs[j, 0]
        rhs[row + 1, j] = dirs[j, 1]
    dc = np.zeros((q, n, 2))
    dl = np.zeros((q, n))
    dt = np.zeros((q, n))
    if not band_factor_solve(band, kl, ku, rhs):
        return False, dc, dl, dt
    for j in range(q):
        for k in range(n):
            b = 3 * pos[k]
            dc[j, k, 0] = rhs[b, j]
            dc[j, k, 1] = rhs[b + 1, j]
            dl[j, k] = rhs[b + 2, j]
        for k in range(n):
            s = 0.0
            for blk in range(3):
                b = k - 1 + blk
                if not closed and (b < 0 or b >= n):
                    continue
                r = 3 * pos[b % n]
                for loc in range(3):
                    s += coef[k, 3 * blk + loc] * rhs[r + loc, j]
            dt[j, k] = s
    for v in dc.ravel():
        if not np.isfinite(v):
            return False, dc, dl, dt
    return True, dc, dl, dt


@njit(cache=True, error_model="numpy")
def release_violations(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray, active: np.ndarray,
) -> int:  # fmt: skip
    """Free the active points whose vertex has come back inside [0, 1]; return how many.

    At a boundary solution t_k = 0 requires the vertex t̃_k <= 0 (|κ| falls away from P_k
    into its segment) and t_k = 1 requires t̃_k >= 1; anything else is a wrong guess of the
    active set, not a solution.
    """
    n = c.shape[0]
    off = 0 if closed else 1
    cp, lp = pad(points, c, lam, closed)
    res, jac, jac_t, _, _ = workspace()
    count = 0
    for k in range(n):
        if active[k] == 0:
            continue
        vertex, _ = fam_point(
            family, mode, shape[k], mu[k], cp[k], cp[k + 1], cp[k + 2], lp[k], lp[k + 1], t[k],
            points[k + off], res, jac, jac_t,
        )  # fmt: skip
        if (active[k] < 0 and vertex > KKT_SLACK) or (active[k] > 0 and vertex < 1.0 - KKT_SLACK):
            active[k] = 0
            count += 1
    return count


@njit(cache=True, error_model="numpy")
def infer_active(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray, active: np.ndarray,
) -> None:  # fmt: skip
    """Set ``active`` from the iterate: the points at a bound whose vertex lies beyond it.

    −1 where t_k = 0 and the vertex t̃_k <= 0, +1 where t_k = 1 and t̃_k >= 1 (a boundary
    solution, as :func:`release_violations` accepts), else 0.
    """
    n = c.shape[0]
    off = 0 if closed else 1
    cp, lp = pad(points, c, lam, closed)
    res, jac, jac_t, _, _ = workspace()
    for k in range(n):
        active[k] = 0
        if 0.0 < t[k] < 1.0:
            continue
        vertex, _ = fam_point(
            family, mode, shape[k], mu[k], cp[k], cp[k + 1], cp[k + 2], lp[k], lp[k + 1], t[k],
            points[k + off], res, jac, jac_t,
        )  # fmt: skip
        if t[k] <= 0.0 and vertex <= KKT_SLACK:
            active[k] = -1
        elif t[k] >= 1.0 and vertex >= 1.0 - KKT_SLACK:
            active[k] = 1


@njit(cache=True, error_model="numpy")
def restart_misses(
    family: int, mode: int, shape: FloatArray, mu: FloatArray, points: FloatArray, closed: bool,
    c: FloatArray, lam: FloatArray, t: FloatArray, near: float,
) -> int:  # fmt: skip
    """Start afresh the points near a bound whose t misses their vertex; return how many.

    A point within ``near`` of a bound of t and more than KICK_MISS from its vertex: at a
    fixed point of the plain step that is no solution (``KICKS``) such a point sits within
    rounding of the bound with its vertex well inside; its join has landed on it, so eq. 5.7
    gives t = 0 or 1 whatever the segment's shape, and its middle control point is left to
    the global step. It gets a cold start's unknowns again (c_k at P_k, t_k and the two
    ratios beside it at ½; an open curve's fixed ends stay), the rest of the iterate stays.
    """
    n = c.shape[0]
    off = 0 if closed else 1
    cp, lp = pad(points, c, lam, closed)
    res, jac, jac_t, _, _ = workspace()
    count = 0
    for k in range(n):
        if not min(t[k], 1.0 - t[k]) < near:
            continue
        vertex, _ = fam_point(
            family, mode, shape[k], mu[k], cp[k], cp[k + 1], cp[k + 2], lp[k], lp[k + 1], t[k],
            points[k + off], res, jac, jac_t,
        )  # fmt: skip
        if not abs(t[k] - min(1.0, max(0.0, vertex))) > KICK_MISS:
            continue
        c[k] = points[k + off]
        t[k] = 0.5
        if closed or k > 0:
            lam[(k - 1) % n] = 0.5
        if closed or k < n - 1:
            lam[k] = 0.5
        count += 1
    return count


@njit(cache=True, error_model="numpy")
def solve(
    family: int, mode: int, shape: FloatArray, mu: FloatArray,
    points: FloatArray, closed: bool, c: FloatArray, lam: FloatArray, t: FloatArray,
    warmup: int, switch: float, attempt_steps: int, halvings: int,
    newton: bool, tol: float, res_tol: float, max_iter: int, damping: float,
) -> tuple[int, int, int, int, float, float]:  # fmt: skip
    """Drive plain and Newton steps on (c, λ, t) in place until convergence.

    Parameters
    ----------
    family : int
        Which family's primitives to use (``KAPPA`` or a basis kind of :mod:`solver.bases`;
        see :func:`fam_point`).
    mode : int
        Rational weights: ``rational.FIXED`` (``shape`` as given) or an automatic rule.
    shape : (n,) float64 array
        Per-point shape parameter (a, or the weight w); automatic weights are written back.
    mu : (n,) float64 array
        Per-point tension μ of the clamped rational weights (eq. 6.8).
    points : (m, 2) float64 array
        Unit-box input points; open: P_0 … P_{n+1}, closed: P_1 … P_n.
    closed : bool
    c : (n, 2) float64 array
        Middle control points (initial guess in, solution out).
    lam, t : (n,) float64 arrays
        Join ratios and point parameters (in and out).
    warmup : int
        Plain iterations before the first Newton attempt (0 for a warm start) …
    switch : float
        … and until the plain step changes the unknowns by less than this.
    attempt_steps : int
        Newton steps one attempt may take; an attempt that has not converged by then is
        undone, and the plain iteration runs twice as many steps as before the next one.
    halvings : int
        Step halvings a Newton step may try before the attempt counts as failed.
    newton : bool
        False runs Algorithm 1 alone (the paper's scheme, kept for comparison).
    tol : float
        Step-change threshold on c, λ and t (unit-box units).
    res_tol : float
        Squared-residual threshold that must hold too.
    max_iter : int
        Cap on the total number of steps, plain and Newton.
    damping : float
        0 for Newton steps; > 0 for Levenberg–Marquardt steps (:func:`damped_normal`).

    Returns
    -------
    status, iterations, plain_steps, newton_steps, last_change, last_merit
        status: CONVERGED, MAX_ITERATIONS (``max_iter`` steps taken), NON_FINITE, or STALLED
        (ended early at a fixed point that is no solution, see ZONES and KICKS).
    """
    n = c.shape[0]
    active = np.zeros(n, dtype=np.int64)
    plain = 0
    steps = 0
    newton_steps = 0
    change = np.inf
    f = np.inf
    budget = warmup
    gate = switch  # the first attempt's switch (after a kick: KICK_SWITCH)
    attempt = 0
    c_save = c.copy()
    l_save = lam.copy()
    t_save = t.copy()
    stalled = 0  # attempts made from a fixed point of the plain step that is no solution
    kicks = 0  # restarts of stuck points from such fixed points (KICKS)
    c_best = c.copy()
    l_best = lam.copy()
    t_best = t.copy()
    a_best = active.copy()
    while steps < max_iter:
        ran = 0
        fixed = False
        while steps < max_iter and (ran < budget or (attempt == 0 and change > gate) or not newton):
            change = plain_step(family, mode, shape, mu, points, closed, c, lam, t)
            plain += 1
            steps += 1
            ran += 1
            if not np.isfinite(change):
                return NON_FINITE, steps, plain, newton_steps, change, f
            if change < tol:
                # the plain iteration reached the fixed point by itself (newton or not); its
                # points at t = 0 or 1 are judged as bounds when their vertex lies beyond
                infer_active(family, mode, shape, mu, points, closed, c, lam, t, active)
                f = merit(family, mode, shape, mu, points, closed, c, lam, t, active)
                if not newton or f < res_tol:
                    return CONVERGED, steps, plain, newton_steps, change, f
                fixed = True  # a fixed point that is no solution: more plain steps cannot leave it
                break
        if steps >= max_iter:
            break
        crawl = change  # the last plain step's change (KICK_CRAWL)
        stalled = stalled + 1 if fixed else 0
        if stalled > len(ZONES):
            # an attempt in every zone has failed from this fixed point (see ZONES)
            if kicks >= KICKS or restart_misses(family, mode, shape, mu, points, closed, c, lam, t, np.inf) == 0:
                f = merit(family, mode, shape, mu, points, closed, c, lam, t, active)
                return STALLED, steps, plain, newton_steps, change, f
            kicks += 1  # its stuck points start afresh, and the plain steps go on (KICKS)
            stalled = 0
            attempt = 0
            budget = KICK_WARMUP
            gate = min(switch, KICK_SWITCH)
            change = np.inf
            continue
        c_save[:] = c
        l_save[:] = lam
        t_save[:] = t
        active[:] = 0
        # where this attempt starts, as the plain iteration left it (KEEP_BELOW)
        f_save = merit(family, mode, shape, mu, points, closed, c, lam, t, active) if family == KAPPA else -np.inf
        zone = ZONES[attempt % len(ZONES)]
        # the merit below which this attempt's first steps are taken whole (RELAXED_STEPS)
        relax = RELAX_BELOW if warmup > 0 or attempt == 0 else RELAX_WARM_BELOW
        done = False
        # the merit of the iterate under ``active``, while known (NaN: to be evaluated)
        known = np.nan
        floor_steps = 0
        best = np.inf  # the attempt's lowest merit so far (RETRY_BELOW), its iterate in *_best
        retries = 0
        frozen = False
        step = -1
        left = attempt_steps  # a retry starts a budget of its own
        while left > 0:
            step += 1
            left -= 1
            if steps >= max_iter:
                break
            freeze = step >= FREEZE_AFTER or frozen
            ok, change, changed, f = newton_step(
                family, mode, shape, mu, points, closed, c, lam, t, active, halvings, zone, freeze,
                damping, relax if step < RELAXED_STEPS else 0.0, known,
            )  # fmt: skip
            newton_steps += 1
            steps += 1
            known = f
            if ok and f < best:
                best = f
                c_best[:] = c
                l_best[:] = lam
                t_best[:] = t
                a_best[:] = active
            floor_steps = floor_steps + 1 if ok and not changed and f < FLOOR_MERIT else 0
            if ok and not changed and f < res_tol and (change < tol or floor_steps >= FLOOR_STEPS):
                if release_violations(family, mode, shape, mu, points, closed, c, lam, t, active) == 0:
                    done = True
                    break
                known = np.nan
                floor_steps = 0
            elif ok and freeze and f < EARLY_RELEASE:
                if release_violations(family, mode, shape, mu, points, closed, c, lam, t, active):
                    known = np.nan
            if not ok:
                if family == KAPPA and best < RETRY_BELOW and retries < RETRIES:
                    # back to the attempt's best iterate, its active set frozen (RETRY_BELOW)
                    c[:] = c_best
                    lam[:] = l_best
                    t[:] = t_best
                    active[:] = a_best
                    known = best
                    frozen = True
                    retries += 1
                    left = attempt_steps
                    continue
                break
        if done:
            return CONVERGED, steps, plain, newton_steps, change, f
        if res_tol <= best < KEEP_BELOW and best < f_save:
            # the plain steps go on from the attempt's best iterate (KEEP_BELOW)
            c[:] = c_best
            lam[:] = l_best
            t[:] = t_best
        else:
            c[:] = c_save
            lam[:] = l_save
            t[:] = t_save
        attempt += 1
        budget = max(2 * budget, 8)
        if KICK_EARLY > 0.0 and kicks < KICKS and crawl < KICK_CRAWL:
            if restart_misses(family, mode, shape, mu, points, closed, c, lam, t, KICK_EARLY) > 0:
                kicks += 1
                attempt = 0
                budget = KICK_WARMUP
                gate = min(switch, KICK_SWITCH)
                change = np.inf
    f = merit(family, mode, shape, mu, points, closed, c, lam, t, active)
    return MAX_ITERATIONS, steps, plain, newton_steps, change, f
