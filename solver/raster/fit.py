"""Fit a traced polyline with a κ-family curve through its salient points, with a fidelity guarantee.

Corners become corner points, the other salient points plain input points. After each
fit, the distance from every traced sample to the fitted curve is measured; in every span
between consecutive input points where it passes ``tolerance``, a point is inserted where
the curve strays most (moved to the sharpest traced sample within a pixel of it, so that
the inserted point is a curvature maximum of the trace as a κ-curve's points must be), and
the curve is refitted, until every span is within tolerance or ``max_rounds`` is reached.
Once the curve is near the trace, each round also nudges the points off the trace along its
normal to cancel the bulge between them (:func:`_nudge`), and the final curve gets two more
rounds: the reported point positions are where the curve passes, within a pixel of the trace.
Straight stretches of the trace get a point inset from each end and none inside
(:func:`_straighten`); where such a stretch strays, the bends next to it get the point.
Distances are exact projections onto the segments around each traced sample's span. For
the κ family with its defaults (the vectorize defaults) the rounds and nudges of a piece run
as one compiled call (:mod:`solver.raster.kappa_loop`, the same numbers as the Python loop,
which the other families and the cases it hands back take).

``simplify`` then drops points (least sharp first) while the curve stays within tolerance and
its mean distance within ``PRUNE_MEAN`` × tolerance, and (κ family) polishes the points'
positions by least squares (:func:`_polish`): fewer segments at a similar or lower mean error.
``simplify_until`` (a :func:`time.perf_counter` instant) bounds it: past it, no further
removal is tried and no polish started; every removal kept so far held the guarantee, so the
curve returned is within tolerance either way, and the path's notes say simplify stopped.

``fit_until`` (an instant too) bounds the refinement itself: past it, a piece inserts no
more points and nudges no more; it is returned as fitted through the points it has, its
measured distances and ``within_tolerance`` say whether the tolerance holds, and its notes
say the fit stopped (:data:`FIT_STOPPED`). A piece reached after that instant is fitted
once, through its salient points. The compiled κ loop checks the instant as each piece
starts (a piece's rounds take milliseconds there); the Python loop every round. For inputs
whose refinement would outlast a request (noise at a tolerance of 0.1 px with the slower
families: several seconds here).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Generator, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit
from scipy.spatial import cKDTree

import solver
from solver.cpus import usable_cpus
from solver.curve import Curve, CurveState
from solver.points import FloatArray, IntArray
from solver.raster import polyline
from solver.raster.salient import CORNER, CURVATURE_MAX, ENDPOINT, Salient
from solver.segments import SegmentSet

#: An inserted point moves to the sharpest trace sample (|κ| at Gaussian scale SHARP_SIGMA px)
#: within SNAP px of where the curve strays most.
SNAP = 1.0
SHARP_SIGMA = 1.0

#: Curve samples per pixel of length when measuring fidelity.
SAMPLES_PER_PX = 3.0

#: Straight stretches of the trace: samples within STRAIGHT_EPS px of one line over at least
#: STRAIGHT_MIN_PX px. Each gets an input point STRAIGHT_INSET px inside either end (unless
#: that end is a piece's end, a corner), the points inside are dropped, and the samples are
#: moved onto the line: a κ-curve through two collinear points next to well-sampled bends
#: stays within a few tenths of a pixel of the line, where points on the line in between
#: would make it ring (each point is a curvature maximum).
STRAIGHT_EPS = 0.15
STRAIGHT_MIN_PX = 24.0
STRAIGHT_INSET = 1.0
#: A piece whose straight stretch covers this share of it, with both its ends (corners where
#: their sides meet) within STRAIGHT_END px of the stretch's line, is a polygon's side.
STRAIGHT_PIECE = 0.5
STRAIGHT_END = 0.5
#: A stretch that ends within STRAIGHT_CORNER px of a piece's end where that end is a corner
#: gets no inset point there: the corner is the stretch's point. An input point a few pixels
#: from a corner is a curvature maximum the trace has not (the corner's rounding is the
#: trace's smoothing), and the κ segment it holds, running from the corner far along the
#: line, bulged off it: the insertion rounds then put points on the line (each one more
#: maximum). Session 32, outline mode, segments at mean boundary px: syn_sketch_junctions
#: 97 at 0.149 → 84 at 0.143 (its T, X and V arms' stretches end 3.5–4 px from their corners);
#: 120 synthetic sketches (seeds 500–619) 2,495 → 2,409 segments, mean 0.2196 → 0.2220 px;
#: the other samples unchanged (kcurve-t: junctions 88 → 71). At 4 and 5 px the junctions the
#: same, the synthetic set 2,444 and 2,418; at 7 px the junctions 95 at 0.201 (stretches that
#: end 6.5–7 px from a corner lost the point that held their bend), at 9 px 100 at 0.217.
STRAIGHT_CORNER = 6.0
#: A corner whose trace the image rounds (a rounded rectangle's corners) is fitted as a smooth
#: point instead (``ROUNDED_CORNERS``, outlines: ``corner_rounding`` given). A corner moves to
#: where its sides' lines meet, and the trace within the corner zone is not checked: over a
#: corner of radius r (turn φ) that vertex is r (1 / cos(φ/2) − 1) off the ink, 2.5 px at r = 6
#: for a right angle, while the path said it was within tolerance. A raster-sharp corner's
#: trace passes its vertex at about ``corner_rounding`` / cos(φ/2) (the trace's smoothing and
#: the image's blur round it: ``pipeline.corner_rounding``); a corner whose trace passes its
#: vertex farther than that by more than ``ROUND_EXCESS`` × tolerance (at least
#: ``ROUND_EXCESS_MIN`` px) is rounded by the drawing, not by the raster. False: until session 46.
ROUNDED_CORNERS = True
ROUND_EXCESS = 0.3
ROUND_EXCESS_MIN = 0.25
#: Whether two straight stretches side by side that together are a polygon's side (one line
#: within STRAIGHT_EPS of its chord, over STRAIGHT_PIECE of the piece and its ends within
#: STRAIGHT_END) count as that side: the stretches' splitting (``polyline.straight_runs``) cuts
#: at the sample farthest from the chord, and on a side between two traced corners (rounded
#: ~1 px, so the chord runs off the side) that may be any sample of the side. An 11 × 64 px bar's
#: long side at 63° came out as two stretches meeting in its middle, each given an inset point
#: there: two points and curves on a straight side. Joining every such pair (not only a side's)
#: cost a held-out sketch's `simplify` 17 → 24 segments. False: until session 45.
JOIN_SIDES = True
#: Where the curve strays inside a straight stretch, the bends next to it get a point (see
#: ``_refine``); a stretch whose stray grew after the last round's bend points (its checked
#: maximum above BEND_PROGRESS × the one before them) gets its point on the line at its worst
#: sample instead. Bend points alone could not reach a tight tolerance: at 0.5 px 7 of the
#: samples' 102 paths (``kappa``, ``epsilon``, ``epsilon-trig``; outline and centreline) ended
#: beyond it after 12 rounds, a bend point per round without effect (the horse's belly 2.596 px
#: off for 4 rounds); now 3, none of them κ (κ: 2 → 0, and at 0.25 px 3 → 0, with the exact
#: projections of ``_segment_nearest``; the εκ families at 0.25 px: 19 and 20, as before;
#: Hermite, not offered by the API, 13 → 7 of 102 at 0.5 px with κ and trig). Going onto
#: the line when the stray merely did not fall (or fell by less than 1%, 5%, 10%) changed κ
#: outputs at 1 px (junctions 0.153 → 0.159 px at the same segments), and a point on the line
#: in every straying span of the stretch instead of one (0.5 px, κ, Hermite, trig: 4 beyond) took the
#: junctions to 101 segments at 0.179 px: not kept.
BEND_PROGRESS = 1.0
#: Where the rounds end within tolerance with points on straight stretches (the BEND_PROGRESS
#: rule's, or the worst sample's when no bend took a point), those points are dropped again
#: where the curve through the others stays within tolerance and its checked mean within
#: PRUNE_MEAN × tolerance (:func:`_off_the_lines`): each is a curvature maximum on a line, put
#: there before the bends beside the stretch had their points, which hold the line once they
#: do. Session 32, outline mode, segments at mean boundary px: syn_sketch_junctions 84 at
#: 0.143 → 74 at 0.150 (the T's stem: four points on its sides, the curve without them 0.19 px
#: off at worst as with them); 120 synthetic sketches 2,409 → 2,405 (mean 0.2220 → 0.2229 px),
#: with ``auto`` 1,755 → 1,752; the other samples and every centreline unchanged. Without the
#: mean bound the junctions 72 at 0.187; with 0.15 × tolerance 81 at 0.144.
LINE_DROP = True

#: ``epsilon`` with its default a = 2/3 is the κ-curve (the εκ cubic degree-elevated from the
#: κ quadratic; the εκ paper, Fig. 1: "when a = 2/3, κ- and εκ-curves are identical"), and
#: vectorize offers no other a: each piece is fitted by the κ loop (fast path, exact
#: projections, simplify's polish) and the final curve is the εκ solve warm from the κ
#: solution (:func:`_elevated`). Fitted through the generic εκ solver instead (until session
#: 19), the same curves took ~5x (1 px) to ~100x (0.25 px) longer and missed tight
#: tolerances where κ kept them (of the samples' 34 paths 2 beyond 0.5 px, 19 beyond 0.25;
#: now none), its nudges and distances being those of the generic path (warm solves capped at
#: NUDGE_MAX_ITERATIONS, distances to dense samples instead of exact projections).
EPSILON_AS_KAPPA = True

#: Segments without an exact SVG form (the trigonometric basis, rational weights above 1)
#: go into the SVG as cubics within SVG_SHARE × ``tolerance`` px of the fitted segment (0.05
#: px at the default 1 px: a quarter of the boundary errors measured against potrace, far
#: inside the fit's guarantee, which thus holds for the SVG to 1.05 × tolerance). The
#: default of :mod:`solver.export.cubic` (1e-6 of the curve's size, for a designer's points)
#: split each trigonometric segment of a traced outline into ~13 cubics. ``epsilon-trig``
#: SVG segments (fitted ones in brackets), session 15: sk_horse 1,129 → 98 (98), syn_circles
#: 1,248 → 88 (88), syn_sketch_junctions 1,083 → 88 (86), syn_wobbly_loop 562 → 51 (50);
#: ``rational`` sk_horse 166 → 139 (139); mean boundary errors unchanged or lower.
SVG_SHARE = 0.05
#: Points are nudged off the trace (:func:`_nudge`) once per refit round when the curve is
#: within NUDGE_START × tolerance, and NUDGE_FINAL rounds on the final curve.
NUDGE_GAIN = 0.8
NUDGE_STEP = 0.5
NUDGE_START = 3.0
NUDGE_FINAL = 2
#: κ with its defaults and without ``simplify``: the final curve's points are polished by
#: least squares (:func:`_polish`, at most FINAL_POLISH_EVALS evaluations, the compiled one
#: on the fit's threads) instead of the NUDGE_FINAL nudges; kept only where it lowers the
#: squared offsets and keeps the curve within tolerance (0: the nudges, as before session 33).
#: ``simplify`` keeps the nudges (its own polishes follow). The nudges move each point along
#: its normal by its window's mean offset, whose fixed point is not the least-squares one; a
#: polish of two evaluations moves the points along the normal and the trace (one Jacobian,
#: one Levenberg–Marquardt step). Session 33, outline mode, same segments everywhere: mean
#: boundary px sk_horse 0.313 → 0.292 (potrace 0.250 + 0.05 is the target), junctions 0.150 →
#: 0.105, wobbly loop 0.240 → 0.223, circles 0.116 → 0.115, star unchanged; 60 held-out
#: synthetic sketches 0.231 → 0.202 (1,240 segments either way); centrelines against their
#: truth: junctions 0.211 → 0.189, wobbly loop 0.243 → 0.215, circles 0.166 → 0.162. Cost,
#: 20 alternated runs (a slow phase of this machine): horse +3–5 ms (21 → 25), junctions
#: +2–4, wobbly loop +2–4, circles +3–5. After the nudges instead of them: horse 0.290, +6 ms;
#: one evaluation is no step (the mean unchanged); normal moves only: 0.297.
FINAL_POLISH_EVALS = 2
#: κ: a round whose fitted curve is already within tolerance ends the insertions at once,
#: without its own nudge (which, unbounded, could push a span out and start another round):
#: the final nudges follow. Session 21, bench/vectorize.py: the same segments on every
#: sample, mean boundary px sk_horse 0.312 → 0.313, syn_sketch_junctions 0.154 → 0.149,
#: syn_wobbly_loop 0.238 → 0.240; 8–11% less time (horse 46.6–48.6 → 41.4–46.0 ms in three
#: alternated runs; a text image of 1,173 glyph outlines 3.43 → 3.19 s, 6,841 → 6,819 segments). The other families keep their
#: round's nudge: with capped nudge refits the ``epsilon-trig`` wobbly loop went 50 → 49
#: segments at a mean 0.250 → 0.286 px without it.
EARLY_FINAL = True
#: A nudged point stays within NUDGE_REACH × tolerance of its traced sample. The curve passes
#: through the point, so that sample is then within tolerance of it; an insertion round's
#: nudge (which takes any maximum: insertions follow) could otherwise leave the curve beyond
#: tolerance exactly at an input point, where no insertion helps: a Hermite piece of the
#: horse at the default 1 px, its point nudged twice by 0.5 px, ended 1 + 3e-14 px from the
#: curve and its path was reported not within tolerance (session 17; κ outputs of the
#: samples kept their segments and errors to the bench's digits).
NUDGE_REACH = 0.95
#: A nudge's refit with a family other than κ (``solver.fit``) may take at most this many
#: iterations warm and as many cold, without the fallback solves or a raised tension
#: (``fallbacks=False``): it starts from the converged curve a fraction of a pixel away, and
#: one that does not converge is dropped anyway. Before, a hopeless nudge (the trigonometric
#: basis can have no solution near the moved points) ran the warm budget, a cold solve of
#: 5,000 iterations and the least-squares fallback: 6,100 iterations, ~4 s on an 80-point
#: piece. A warm start that fails can still converge cold in a few dozen steps, so the cold
#: try stays. ``simplify``'s prune trials (the curve without one point, warm from the curve
#: with it; dropped unless converged) get the same budget since session 20: with the
#: pipeline's 1,000 trig steps and the fallbacks, the 48 trials of one 48-point piece of a
#: fuzz sketch (118 × 77 noise, 0.1 px) took 4.5 s, now 1.0 s, that sketch 27 → 19 s; the
#: samples' ``simplify`` outputs (trig and rational) are the same bit for bit.
NUDGE_MAX_ITERATIONS = 400
#: ``simplify``: a point whose removal leaves the curve within PRUNE_NUDGE × tolerance gets
#: one nudge round (κ family: a polish, below) to bring it back within tolerance; a removal
#: is kept only while the mean distance of the checked samples stays within PRUNE_MEAN ×
#: tolerance as well, so that fewer segments do not cost more than a fraction of the bound.
PRUNE_NUDGE = 1.5
PRUNE_MEAN = 0.28
#: ``simplify``, κ family: the prune and the final polish run again while the polished
#: positions let more points go, at most PRUNE_PASSES times in all (the polish moves every
#: point, so removals that failed before can succeed after it). Session 18, outline mode,
#: bench figures (segments at mean boundary px), all with the polish held within reach of
#: the trace (:func:`_polish`): one pass at PRUNE_MEAN 0.3 sk_horse 90 at 0.298,
#: syn_sketch_junctions 64 at 0.085, syn_wobbly_loop 49 at 0.198; four passes at 0.3: 82 at
#: 0.302 (above potrace's 0.250 + 0.05), 61 at 0.088, 44 at 0.235; four at 0.28: 84 at
#: 0.292, 61 at 0.088, 44 at 0.235, at 1.0–1.6× one pass's time; the circles and the star
#: unchanged throughout, and no fourth pass removed anything on the samples. The other
#: families (no polish, one pass) lose a few removals to the smaller budget:
#: ``epsilon-trig`` horse, junctions, wobbly +1 segment each, at 0.004, 0.001 and 0.031 px less.
PRUNE_PASSES = 4
#: A removal trial that leaves the curve more than PRUNE_HOPELESS × the tolerance from the
#: trace over the span the point leaves (before any polish) is not made again in a later
#: pass while the point has the same two neighbours: the passes between only polish the
#: points, which moves them by a fraction of the tolerance. On the samples (horse, junctions,
#: wobbly loop, circles) 206 of 681 trials were such repeats and none of them kept a removal.
PRUNE_HOPELESS = 3.0
#: ``simplify``, κ family: the input points are polished by least squares (:func:`_polish`):
#: each movable point moves along the trace's normal and tangent, at most POLISH_MOVE px
#: either way, to minimise the squared offsets of the checked samples from the curve; at
#: most POLISH_EVALS evaluations of the residuals (POLISH_FINAL_EVALS on the final points),
#: stopping once steps are below POLISH_XTOL px. The Jacobian is exact (implicit function
#: theorem). With finite differences instead (kept to compare), a point's move is taken to
#: act on POLISH_REACH spans either side of it, the Jacobian's sparsity. With the exact
#: Jacobian an evaluation costs ~4× less, so POLISH_EVALS went from 5 to 8 (session 7:
#: junctions 66 → 65 segments at 0.084 px, the wobbly loop 51 → 50 at 0.210 px).
POLISH_MOVE = 1.5
POLISH_REACH = 3
POLISH_EVALS = 8
POLISH_FINAL_EVALS = 20
POLISH_XTOL = 1e-3
#: Above POLISH_DENSE moves the exact Jacobian is sparse (entries within POLISH_REACH + 1
#: segments of each move's point) and its normal equations are summed row by row (below, by
#: BLAS from the dense Jacobian). scipy's ``least_squares`` (``method="trf"``, kept to compare
#: with) solves its trust-region steps by LSMR, at most POLISH_LSMR_STEPS iterations each. The
#: 4× upscaled horse (1312 × 1600), simplify, session 7: dense 19 s, sparse 6.5 s, with the
#: LSMR cap 5.5 s (finite differences: 10 s). Session 16, :func:`_box_lm` instead of scipy's
#: trust region (the step's solve by LSMR or an SVD of the tall Jacobian cost more than the
#: refits): the polishes of sk_horse's simplify 230 → 120 ms, the wobbly loop's 650 → 230
#: ms; 40 synthetic sketches 6.5 → 3.9 s with 659 segments at 0.219 px against 655 at 0.218;
#: with the factorisation on the envelope (:func:`_cholesky`) 3.2 s, and the 4× upscaled horse
#: 5.1 → 3.0 s (961 segments either way; the defaults: 0.7 s, 1,075).
POLISH_DENSE = 40
#: A polish's trial refit (a Levenberg–Marquardt step) starts at the first-order prediction of
#: the solution there (:func:`_predicted`, from the derivatives its normal equations were taken
#: with) instead of the latest evaluation's solution, and the polish's solution is refitted from
#: its own evaluation's state. Session 43, the same solutions in fewer steps where a polish
#: takes several LM steps (``simplify`` on four samples at 1 and 0.5 px: 233,083 → 158,696);
#: the final polishes' single step: the horse's 1,008 → 573, 288 others' about the same
#: (12,228 → 12,139): a step that moves a point's join across a bound of t (a fold of the
#: solution in the points) costs 40–160 steps from either start.
POLISH_PREDICT = True
POLISH_LSMR_STEPS = 20
#: The note of a piece whose ``simplify`` stopped at its time budget (``simplify_until``).
SIMPLIFY_STOPPED = ("simplify stopped at its time budget: points it had not tried to drop are kept "
                    "(the curve is within tolerance)")  # fmt: skip
#: The note of a piece whose refinement stopped at its time budget (``fit_until``).
FIT_STOPPED = ("the fit stopped at its time budget: no more points were inserted, so the curve may "
               "stray beyond the tolerance (see within_tolerance and max_error)")  # fmt: skip


@dataclass(slots=True)
class FittedPath:
    """A fitted path: one curve per piece between corners (one curve if it has none).

    ``index``/``kind``/``score``/``inserted``/``peak`` describe every input point of the path
    in order (corners once); ``position`` is where it went in (corners: where their sides meet).
    ``peak`` (:func:`_peak_flags`) is None for corners and open ends.
    """

    curves: list[Curve]
    closed: bool
    index: IntArray
    kind: list[str]
    score: FloatArray
    inserted: list[bool]
    peak: list[bool | None]
    position: FloatArray
    rounds: int
    max_error: float
    mean_error: float
    within_tolerance: bool
    notes: list[str] = field(default_factory=list)
    #: ``simplify`` stopped at its time budget in some piece (:data:`SIMPLIFY_STOPPED`)
    simplify_stopped: bool = False
    #: the refinement stopped at its time budget in some piece (:data:`FIT_STOPPED`)
    fit_stopped: bool = False
    #: solver steps (plain and Newton) of every fit made for this path: the refinement's refits
    #: and nudges, the final polish (κ) or nudges, simplify's trials and polish, the settling (and εκ) fits
    iterations: int = 0
    #: how close (px) the SVG's cubics stay to segments without an SVG form (SVG_SHARE)
    svg_tolerance: float = SVG_SHARE

    @property
    def segments(self) -> list[dict[str, Any]]:
        """Every piece's segments, in path order."""
        return [s for c in self.curves for s in c.segments]

    def path_data(self) -> tuple[str, float]:
        """SVG path data (one ``M``, every piece's commands, ``Z`` when closed) and its error.

        Segments without an exact SVG form (trigonometric, rational w > 1) are written as
        cubics within ``svg_tolerance`` px of them; the error is the largest distance (px)
        between those cubics and the segments (0: exact).
        """
        from solver.export.svg import path_data_and_error

        parts = []
        worst = 0.0
        for k, c in enumerate(self.curves):
            d, err = path_data_and_error(c, tolerance=self.svg_tolerance)
            worst = max(worst, err)
            if d.endswith(" Z"):
                d = d[:-2]
            if k:
                d = d.split(" ", 3)[3] if d.count(" ") >= 3 else ""
            parts.append(d)
        return " ".join(p for p in parts if p) + (" Z" if self.closed else ""), worst


@dataclass(frozen=True)
class _QuickDiagnostics:
    converged: bool = True
    straight: bool = False


#: The solver steps of the path being fitted (:func:`fit_polyline`): every refit adds its own.
_STEPS: ContextVar[list[int] | None] = ContextVar("kcurve_fit_steps", default=None)


def _count(steps: int) -> None:
    tally = _STEPS.get()
    if tally is not None:
        tally[0] += steps


@dataclass(frozen=True)
class _Quick:
    """A curve from :func:`solver.fitting.refit_kappa` or ``refit_family``, without a Curve's diagnostics.

    What the refinement loop reads of a :class:`Curve` (its controls, basis and state); the
    diagnostics cost as much as the solve on the loop's small pieces. :func:`_settle` makes
    the kept one a :class:`Curve`. ``family`` and ``params`` are the refit's (for the settle).
    """

    controls: FloatArray
    state: CurveState
    closed: bool
    basis: int | None = None
    shapes: FloatArray | None = None
    family: str = "kappa"
    params: dict[str, Any] | None = None
    diagnostics: _QuickDiagnostics = _QuickDiagnostics()

    def evaluate(self, u: FloatArray) -> FloatArray:
        """Points at global parameters ``u`` ∈ [0, m] (as :meth:`Curve.evaluate`)."""
        m = len(self.controls)
        seg = np.minimum(np.floor(u).astype(np.int64), m - 1)
        ss = SegmentSet(self.controls, self.basis, self.shapes if self.basis is not None else None)
        return ss.evaluate(seg, u - seg)


#: Families whose loop refits take :func:`solver.fitting.refit_family` (a shape per point),
#: and the options it takes of them.
_SHAPED = frozenset({"epsilon", "epsilon-trig"})
_SHAPED_KEYS = frozenset({"a", "max_iterations"})


#: A curve of the refinement loop: a full fit, or a fast-path one.
Fitted = Curve | _Quick


def _refit(
    at: FloatArray, closed: bool, family: str, opts: dict[str, Any], state: CurveState | None,
    fallbacks: bool = True,
) -> Fitted:  # fmt: skip
    """The curve through ``at``: the fast κ path where it applies, else :func:`solver.fit`.

    ``fallbacks`` False is :func:`solver.fit`'s (the fast κ path has none).
    """
    if family == "kappa" and not opts:
        from solver.fitting import line_curve, refit_kappa

        if len(at) == 2 and not closed:  # a corner-to-corner line (fit's closed form, directly)
            return line_curve(at)
        got = refit_kappa(at, closed, state)
        if got is not None:
            _count(got[2])
            return _Quick(got[0], got[1], closed)
    elif family in _SHAPED and opts.keys() <= _SHAPED_KEYS:
        from solver.fitting import refit_family

        params = {k: v for k, v in opts.items() if k != "max_iterations"}
        shaped = refit_family(at, closed, family, params, state, opts.get("max_iterations"), fallbacks)
        if isinstance(shaped, Curve):  # not converged, or a |κ| minimum: fit's own curve
            _count(shaped.diagnostics.iterations)
            return shaped
        if shaped is not None:
            _count(shaped.steps)
            return _Quick(shaped.controls, shaped.state, closed, shaped.basis, shaped.shapes, family, params)
    curve = solver.fit(at, closed=closed, family=family, measure=False, state=state, fallbacks=fallbacks, **opts)
    _count(curve.diagnostics.iterations)
    return curve


def _settle(curve: Fitted, at: FloatArray, closed: bool) -> Curve:
    """A :class:`Curve` for ``curve`` through ``at``.

    A fast-path curve is assembled from its own converged state
    (:func:`solver.fitting.settle_refit`), which gives its segments and diagnostics.
    """
    if isinstance(curve, _Quick):
        from solver.fitting import settle_refit

        settled = settle_refit(at, closed, curve.state, curve.family, curve.params)
        _count(settled.diagnostics.iterations)
        return settled
    return curve


def _elevated(curve: Curve, dist: FloatArray, notes: list[str]) -> Curve:
    """The εκ-curve (``epsilon``, a = 2/3) through ``curve``'s points, warm from its κ solution.

    At a = 2/3 the εκ cubic is the κ quadratic degree-elevated, and the two curves are one
    (εκ paper, Fig. 1 and eq. 1): the warm solve starts at its solution. What the κ loop
    measured holds for the returned curve to within their largest distance, which is measured
    (~1e-14 px on the samples) and added to ``dist`` (the traced samples' distances) so that
    the reported errors bound the returned curve's.
    """
    m = len(curve.controls)
    try:
        got = solver.fit(curve.points, closed=curve.closed, family="epsilon", measure=False, state=curve.state)
        _count(got.diagnostics.iterations)
    except solver.SolverError as exc:
        notes.append(f"the εκ solve through the κ points failed ({exc}); the κ-curve is kept")
        return curve
    gap = np.inf
    if len(got.controls) == m:
        u = np.linspace(0.0, m, 16 * m + 1)
        gap = float(np.hypot(*(got.evaluate(u) - curve.evaluate(u)).T).max()) if m else 0.0
    if not np.isfinite(gap) or gap > 1e-6 * max(1.0, float(np.ptp(curve.points))):
        notes.append(f"the εκ solve through the κ points is not the κ-curve ({len(got.controls)} segments for "
                     f"{m}, {gap:.3g} px apart); the κ-curve is kept")  # fmt: skip
        return curve
    dist += gap
    return got


def _peak_flags(curve: Curve, count: int) -> list[bool | None]:
    """Per input point of ``curve`` (``count`` of them): whether its |κ| has a local maximum there.

    A point's parameter t strictly inside its segment means the vertex condition holds there,
    so the segment's |κ| peaks at the point; t at 0 or 1 is a boundary solution (the curve
    passes through the point at a segment end, where it is flattest or inflects), and a
    straight curve has no peak. An open curve's ends come out as None.
    """
    off = 0 if curve.closed else 1
    flags: list[bool | None] = [None] * count
    t = np.asarray(curve.state.parameters) if curve.state is not None else np.zeros(0)
    for k in range(off, count - off):
        j = k - off
        flags[k] = bool(j < len(t) and 0.0 < t[j] < 1.0) and not curve.diagnostics.straight
    return flags


def sample_curve(curve: Fitted) -> FloatArray:
    """Points along the curve, about ``SAMPLES_PER_PX`` per pixel of control-polygon length."""
    ctrl = curve.controls
    m = len(ctrl)
    length = float(np.hypot(*np.diff(ctrl, axis=1).reshape(-1, 2).T).sum())
    per = int(np.clip(length * SAMPLES_PER_PX / max(m, 1), 8, 4000))
    if curve.basis is None and ctrl.shape[1] == 3:
        # polynomial quadratics (lines are stored as degenerate quadratics): closed form
        t = np.linspace(0.0, 1.0, per + 1)[None, :, None]
        q0, c, q2 = ctrl[:, None, 0], ctrl[:, None, 1], ctrl[:, None, 2]
        pts = (1 - t) ** 2 * q0 + 2 * t * (1 - t) * c + t**2 * q2
        return np.asarray(pts.reshape(-1, 2), dtype=np.float64)
    u = np.linspace(0.0, m, per * m + 1)
    return curve.evaluate(u)


def nearest(
    curve: Fitted, pts: FloatArray, normals: FloatArray, idx: list[int] | None = None
) -> tuple[FloatArray, FloatArray]:
    """Per traced sample: distance to the curve, and the offset along its normal.

    With the input indices ``idx`` of a curve with one segment per point, each sample is
    measured against the few segments around the points it lies between: a κ-curve's
    (polynomial quadratics) by exact projection (:func:`_project_local`), the other families'
    against their dense samples (:func:`_nearest_sampled`): fast, and a sample is never
    matched to another part of the curve that happens to pass near (the far side of a thin
    stroke). Otherwise the nearest of dense curve samples anywhere.
    """
    ctrl = curve.controls
    m = len(ctrl)
    if idx is not None and len(idx) >= 2 and m == (len(idx) if curve.closed else max(len(idx) - 2, 1)):
        # one segment per point (two points: one line): each sample's window of segments
        lo, hi = _windows(idx, len(pts), curve.closed)
        if curve.basis is None and ctrl.shape[1] == 3:
            dist, off, _, _ = _project_local(ctrl, curve.closed, lo, hi, pts, normals)
            return dist, off
        samples = sample_curve(curve)
        return _nearest_sampled(samples, (len(samples) - 1) // m, m, curve.closed, lo, hi, pts, normals)
    samples = sample_curve(curve)
    d, j = cKDTree(samples).query(pts)
    off = np.sum((pts - samples[j]) * normals, axis=1)
    return np.asarray(d, dtype=np.float64), np.asarray(off, dtype=np.float64)


def _windows(idx: list[int], n: int, closed: bool) -> tuple[IntArray, IntArray]:
    """Per sample of ``n``: the first and last κ-curve segment around the span it lies in.

    ``idx`` are the input samples, ascending; sample j lies in the span of the last of them
    at or before it (a closed curve's samples before the first: in the last span).
    """
    return _spans(np.asarray(idx, dtype=np.int64), n, closed)


@njit(cache=True)
def _spans(idx: IntArray, n: int, closed: bool) -> tuple[IntArray, IntArray]:
    count = idx.shape[0]
    m = count if closed else max(count - 2, 1)
    lo = np.empty(n, dtype=np.int64)
    hi = np.empty(n, dtype=np.int64)
    p = 0  # how many input samples are at or before sample j
    for j in range(n):
        while p < count and idx[p] <= j:
            p += 1
        k = p - 1
        if closed:
            k = count - 1 if k < 0 else k
            lo[j], hi[j] = k - 1, k + 2
        else:
            k = min(max(k, 0), count - 2)
            lo[j], hi[j] = max(k - 2, 0), min(k + 1, m - 1)
    return lo, hi


@njit(cache=True)
def _block_sum(a: FloatArray, start: int, count: int) -> float:
    """Numpy's float64 sum of at most 128 values: a plain loop below 8, else 8 accumulators."""
    if count < 8:
        res = 0.0
        for i in range(count):
            res += a[start + i]
        return res
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    while i < count - count % 8:
        b = start + i
        r0, r1, r2, r3 = r0 + a[b], r1 + a[b + 1], r2 + a[b + 2], r3 + a[b + 3]
        r4, r5, r6, r7 = r4 + a[b + 4], r5 + a[b + 5], r6 + a[b + 6], r7 + a[b + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < count:
        res += a[start + i]
        i += 1
    return float(res)


@njit(cache=True)
def _pairwise_sum(a: FloatArray, start: int, count: int) -> float:
    """``a[start:start + count].sum()`` as numpy sums float64, bit for bit.

    numpy splits a sum of more than 128 values in two (the first part a multiple of 8 long)
    and adds the parts' sums; that recursion is walked here with an explicit stack (numba's
    on-disk cache cannot hold a recursive function).
    """
    if count <= 128:
        return _block_sum(a, start, count)
    depth = 64
    s_at = np.empty(depth, dtype=np.int64)
    s_len = np.empty(depth, dtype=np.int64)
    stage = np.zeros(depth, dtype=np.int64)
    vals = np.empty(depth)
    top, nv = 0, 0
    s_at[0], s_len[0] = start, count
    while top >= 0:
        at, size = s_at[top], s_len[top]
        if size <= 128:
            vals[nv] = _block_sum(a, at, size)
            nv += 1
            top -= 1
            continue
        half = size // 2
        half -= half % 8
        if stage[top] == 0:  # the first part next
            stage[top] = 1
            top += 1
            s_at[top], s_len[top], stage[top] = at, half, 0
        elif stage[top] == 1:  # then the second
            stage[top] = 2
            top += 1
            s_at[top], s_len[top], stage[top] = at + half, size - half, 0
        else:  # both summed: combine
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            top -= 1
    return float(vals[0])


@njit(cache=True)
def _nudged(
    pos: FloatArray, off: FloatArray, normals: FloatArray, centre: IntArray, start: IntArray, length: IntArray,
    closed: bool, gain: float, most: float, anchor: FloatArray, reach: float,
) -> FloatArray:  # fmt: skip
    """One nudge round's positions (see :func:`_nudge`).

    Each ``centre`` sample moves along its normal by ``gain`` × the mean offset of its window
    (``length`` samples from ``start``, cyclic if closed), at most ``most`` px either way, and
    stays within ``reach`` px of its ``anchor`` (its traced sample).
    """
    n = off.shape[0]
    trial = pos.copy()
    buf = np.empty(max(length.max(), 1) if length.shape[0] else 1)
    for q in range(centre.shape[0]):
        i = centre[q]
        for r in range(length[q]):
            buf[r] = off[(start[q] + r) % n] if closed else off[start[q] + r]
        step = min(max(gain * (_pairwise_sum(buf, 0, length[q]) / length[q]), -most), most)
        x = pos[i, 0] + step * normals[i, 0] - anchor[i, 0]
        y = pos[i, 1] + step * normals[i, 1] - anchor[i, 1]
        far = math.hypot(x, y)
        shrink = reach / far if far > reach else 1.0
        trial[i, 0] = anchor[i, 0] + shrink * x
        trial[i, 1] = anchor[i, 1] + shrink * y
    return trial


@njit(cache=True, error_model="numpy")
def _nearest_sampled(
    samples: FloatArray, per: int, m: int, closed: bool, lo: IntArray, hi: IntArray, pts: FloatArray,
    normals: FloatArray,
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """Per traced sample: distance and normal offset to the nearest sample of segments ``lo[j]..hi[j]``.

    Cyclic if closed; segment s's samples are ``s·per … (s+1)·per``. The window's middle
    segment is scanned first; a segment whose samples' box lies farther than the nearest so
    far is skipped (the same answer as scanning every one).
    """
    n = pts.shape[0]
    box = np.empty((m, 4))
    for s in range(m):
        box[s, 0] = box[s, 2] = samples[s * per, 0]
        box[s, 1] = box[s, 3] = samples[s * per, 1]
        for q in range(s * per, (s + 1) * per + 1):
            box[s, 0] = min(box[s, 0], samples[q, 0])
            box[s, 1] = min(box[s, 1], samples[q, 1])
            box[s, 2] = max(box[s, 2], samples[q, 0])
            box[s, 3] = max(box[s, 3], samples[q, 1])
    dist = np.empty(n)
    off = np.empty(n)
    for j in range(n):
        px, py = pts[j, 0], pts[j, 1]
        best = math.inf
        bx = by = 0.0
        mid = (lo[j] + hi[j]) // 2
        for r in range(hi[j] - lo[j] + 2):
            s0 = mid if r == 0 else lo[j] + r - 1
            if r > 0 and s0 == mid:
                continue
            s = s0 % m if closed else s0
            if s < 0 or s >= m:
                continue
            gx = max(0.0, box[s, 0] - px, px - box[s, 2])
            gy = max(0.0, box[s, 1] - py, py - box[s, 3])
            if gx * gx + gy * gy > best:
                continue
            for q in range(s * per, (s + 1) * per + 1):
                dx, dy = samples[q, 0] - px, samples[q, 1] - py
                dd = dx * dx + dy * dy
                if dd < best:
                    best, bx, by = dd, samples[q, 0], samples[q, 1]
        dist[j] = math.sqrt(best)
        off[j] = (px - bx) * normals[j, 0] + (py - by) * normals[j, 1]
    return dist, off


@njit(cache=True, error_model="numpy")
def _project_local(
    ctrl: FloatArray, closed: bool, lo: IntArray, hi: IntArray, pts: FloatArray, normals: FloatArray
) -> tuple[FloatArray, FloatArray, IntArray, FloatArray]:  # fmt: skip
    """Exact distance from each sample to quadratic segments ``lo[j]..hi[j]`` (cyclic if closed).

    Per segment: the best of 9 parameters, then Newton steps on (Q(t) − p)·Q′(t) = 0 within
    [0, 1]. Returns the distance and the offset (p − Q)·normal of the nearest point found,
    and its segment and parameter.

    The window's middle segment is measured first; a segment whose control points' box lies
    farther than that is skipped (the segment lies inside the box, so it cannot be nearer):
    the same answer as measuring every segment, in about half the time.
    """
    n = pts.shape[0]
    m = ctrl.shape[0]
    dist = np.empty(n)
    off = np.empty(n)
    seg = np.zeros(n, dtype=np.int64)
    par = np.zeros(n)
    for j in range(n):
        px, py = pts[j, 0], pts[j, 1]
        mid = (lo[j] + hi[j]) // 2
        mid = mid % m if closed else min(max(mid, 0), m - 1)
        bound, mid_t = _segment_nearest(ctrl, mid, px, py)
        best = math.inf
        bx = by = 0.0
        for s0 in range(lo[j], hi[j] + 1):
            s = s0 % m if closed else s0
            if s < 0 or s >= m:
                continue
            if s == mid:
                dd, t = bound, mid_t
            else:
                gx = max(0.0, min(ctrl[s, 0, 0], ctrl[s, 1, 0], ctrl[s, 2, 0]) - px,
                         px - max(ctrl[s, 0, 0], ctrl[s, 1, 0], ctrl[s, 2, 0]))  # fmt: skip
                gy = max(0.0, min(ctrl[s, 0, 1], ctrl[s, 1, 1], ctrl[s, 2, 1]) - py,
                         py - max(ctrl[s, 0, 1], ctrl[s, 1, 1], ctrl[s, 2, 1]))  # fmt: skip
                if gx * gx + gy * gy > bound:
                    continue
                dd, t = _segment_nearest(ctrl, s, px, py)
            if dd < best:
                best = dd
                ax, ay = ctrl[s, 0, 0], ctrl[s, 0, 1]
                ux, uy = ctrl[s, 1, 0] - ax, ctrl[s, 1, 1] - ay
                wx, wy = ax - 2.0 * ctrl[s, 1, 0] + ctrl[s, 2, 0], ay - 2.0 * ctrl[s, 1, 1] + ctrl[s, 2, 1]
                bx = ax + t * (2.0 * ux + t * wx)
                by = ay + t * (2.0 * uy + t * wy)
                seg[j] = s
                par[j] = t
        dist[j] = math.sqrt(best)
        off[j] = (px - bx) * normals[j, 0] + (py - by) * normals[j, 1]
    return dist, off, seg, par


@njit(cache=True, error_model="numpy", inline="always")
def _segment_nearest(ctrl: FloatArray, s: int, px: float, py: float) -> tuple[float, float]:
    """Squared distance from (px, py) to quadratic segment ``s``, and the parameter where it is found.

    The nearest point is an end of the segment or a root of g(t) = (Q(t) − p)·Q′(t)/2, a
    cubic. The roots of g′ (a quadratic, in closed form) cut [0, 1] into at most three
    stretches where g is monotone; in each where g rises through zero (a local minimum of
    the distance) the root is found by Newton's method kept inside its bracket (bisection
    where a step would leave it). Exact for any segment: a grid of start parameters with
    plain Newton steps (until session 18) overshot on segments whose speed varies a lot
    along them, as a κ-curve's long segment next to a short one does, and reported the
    distance to the segment's end: 0.5 px for a sample 0.02 px from the curve.
    """
    ax, ay = ctrl[s, 0, 0], ctrl[s, 0, 1]
    ux, uy = ctrl[s, 1, 0] - ax, ctrl[s, 1, 1] - ay
    wx, wy = ax - 2.0 * ctrl[s, 1, 0] + ctrl[s, 2, 0], ay - 2.0 * ctrl[s, 1, 1] + ctrl[s, 2, 1]
    dx, dy = ax - px, ay - py
    # Q(t) − p = d + 2t u + t² w and Q′(t)/2 = u + t w: g(t) = c3 t³ + c2 t² + c1 t + c0
    c3 = wx * wx + wy * wy
    c2 = 3.0 * (ux * wx + uy * wy)
    c1 = dx * wx + dy * wy + 2.0 * (ux * ux + uy * uy)
    c0 = dx * ux + dy * uy
    # the stretches' ends: 0, the roots of g′ = 3 c3 t² + 2 c2 t + c1 inside (0, 1), 1 (unused
    # places hold 1: an empty stretch, and an end measured twice), in scalars: no allocation
    # on this hot path
    r_a, r_b = 1.0, 1.0
    qa, qb, qc = 3.0 * c3, 2.0 * c2, c1
    disc = qb * qb - 4.0 * qa * qc
    if qa != 0.0 and disc > 0.0:
        root = math.sqrt(disc)
        q = -0.5 * (qb + root) if qb >= 0.0 else -0.5 * (qb - root)
        r1 = q / qa
        r2 = qc / q if q != 0.0 else r1
        for r in (min(r1, r2), max(r1, r2)):
            if 0.0 < r < 1.0:
                if r_a == 1.0:
                    r_a = r
                else:
                    r_b = r
    cuts = (0.0, r_a, r_b, 1.0)
    count = 4
    best = math.inf
    best_t = 0.0
    for k in range(count):  # the ends of the stretches: candidates too (the segment's ends)
        tt = cuts[k]
        qx = dx + tt * (2.0 * ux + tt * wx)
        qy = dy + tt * (2.0 * uy + tt * wy)
        dd = qx * qx + qy * qy
        if dd < best:
            best, best_t = dd, tt
    for k in range(count - 1):
        lo, hi = cuts[k], cuts[k + 1]
        g_lo = ((c3 * lo + c2) * lo + c1) * lo + c0
        g_hi = ((c3 * hi + c2) * hi + c1) * hi + c0
        if not (g_lo < 0.0 < g_hi):
            continue
        tt = 0.5 * (lo + hi)
        for _ in range(60):
            g = ((c3 * tt + c2) * tt + c1) * tt + c0
            if g < 0.0:
                lo = tt
            elif g > 0.0:
                hi = tt
            else:
                break
            dg = (3.0 * c3 * tt + 2.0 * c2) * tt + c1
            step = tt - g / dg if dg > 0.0 else 0.5 * (lo + hi)
            if not lo < step < hi:
                step = 0.5 * (lo + hi)
            if abs(step - tt) <= 1e-15 or hi - lo <= 1e-15:
                tt = step
                break
            tt = step
        qx = dx + tt * (2.0 * ux + tt * wx)
        qy = dy + tt * (2.0 * uy + tt * wy)
        dd = qx * qx + qy * qy
        if dd < best:
            best, best_t = dd, tt
    return best, best_t


@njit(cache=True, error_model="numpy", inline="always")
def _join_move(
    dc: FloatArray, dl: FloatArray, c: FloatArray, lam: FloatArray, col: int, a: int, b: int, d: int
) -> float:  # fmt: skip
    """Coordinate d of the move of the join (1 − λ_a) c_a + λ_a c_b by move ``col``."""
    la = float(lam[a])
    return float((1.0 - la) * dc[col, a, d] + la * dc[col, b, d] + dl[col, a] * (c[b, d] - c[a, d]))


@njit(cache=True, error_model="numpy")
def _offset_jacobian(
    ctrl: FloatArray, closed: bool, seg: IntArray, par: FloatArray, pts: FloatArray, normals: FloatArray,
    c: FloatArray, lam: FloatArray, dc: FloatArray, dl: FloatArray, near: IntArray, reach: int,
) -> tuple[IntArray, IntArray, FloatArray]:  # fmt: skip
    """Derivatives of the samples' offsets (p − Q(τ*))·n by moves of the curve's input points.

    ``ctrl`` are a κ-curve's segments, ``c`` and ``lam`` its middles and join ratios, and
    ``dc`` (q, n, 2), ``dl`` (q, n) their derivatives by q moves
    (:func:`solver.local_global.point_sensitivity`, in the same coordinates). Sample j lies
    on segment ``seg[j]`` at parameter ``par[j]``, the nearest point τ*, which moves with the
    segment: dτ* = −∂g/∂ctrl·dctrl / ∂g/∂τ for g = (Q − p)·Q′, also at a join.

    Only the moves of points within ``reach`` segments of a sample's (``near``: each move's
    point's segment) are entered: a κ-curve's response to a point decays fast along it.
    Returns the entries as coordinates: row, column, value.
    """
    n = c.shape[0]
    rows = pts.shape[0]
    q = dc.shape[0]
    width = min(q, 2 * (2 * reach + 1))  # at most two moves per point within reach
    out_r = np.empty(rows * width, dtype=np.int64)
    out_c = np.empty(rows * width, dtype=np.int64)
    out_v = np.empty(rows * width)
    count = 0
    d0 = np.empty(2)
    d1 = np.empty(2)
    d2 = np.empty(2)
    # the moves by their point's segment (``near`` is ascending): those of segment k are
    # columns first[k] … first[k + 1] − 1, so each row visits only the segments within reach
    first = np.searchsorted(near, np.arange(n + 1))
    span = min(2 * reach + 1, n) if closed else 2 * reach + 1
    for j in range(rows):
        s = seg[j]
        t = par[j]
        a0, a1, a2 = (1.0 - t) ** 2, 2.0 * t * (1.0 - t), t * t
        b0, b1, b2 = -2.0 * (1.0 - t), 2.0 - 4.0 * t, 2.0 * t  # derivatives of the Bernstein weights
        qx = a0 * ctrl[s, 0, 0] + a1 * ctrl[s, 1, 0] + a2 * ctrl[s, 2, 0]
        qy = a0 * ctrl[s, 0, 1] + a1 * ctrl[s, 1, 1] + a2 * ctrl[s, 2, 1]
        vx = b0 * ctrl[s, 0, 0] + b1 * ctrl[s, 1, 0] + b2 * ctrl[s, 2, 0]
        vy = b0 * ctrl[s, 0, 1] + b1 * ctrl[s, 1, 1] + b2 * ctrl[s, 2, 1]
        wx = 2.0 * (ctrl[s, 0, 0] - 2.0 * ctrl[s, 1, 0] + ctrl[s, 2, 0])
        wy = 2.0 * (ctrl[s, 0, 1] - 2.0 * ctrl[s, 1, 1] + ctrl[s, 2, 1])
        ex, ey = qx - pts[j, 0], qy - pts[j, 1]
        h = vx * vx + vy * vy + ex * wx + ey * wy
        # at a join the nearest point slides on into the next segment (G1: the same first
        # order); only an open curve's own ends hold it
        held = not closed and ((s == 0 and t <= 0.0) or (s == n - 1 and t >= 1.0))
        inside = h > 0.0 and not held
        nx, ny = normals[j, 0], normals[j, 1]
        prev = s - 1 if s > 0 else (n - 1 if closed else -1)
        nxt = s + 1 if s < n - 1 else (0 if closed else -1)
        for step in range(span):
            k = s - reach + step
            if closed:
                k %= n
            elif k < 0 or k >= n:
                continue
            for col in range(first[k], first[k + 1]):
                # the segment's control derivatives: Q_{s,0} = (1 − λ_{s−1}) c_{s−1} + λ_{s−1} c_s, …
                for d in range(2):
                    d1[d] = dc[col, s, d]
                    # an open curve's first and last ends do not move
                    d0[d] = _join_move(dc, dl, c, lam, col, prev, s, d) if prev >= 0 else 0.0
                    d2[d] = _join_move(dc, dl, c, lam, col, s, nxt, d) if nxt >= 0 else 0.0
                dqx = a0 * d0[0] + a1 * d1[0] + a2 * d2[0]
                dqy = a0 * d0[1] + a1 * d1[1] + a2 * d2[1]
                dtau = 0.0
                if inside:
                    dvx = b0 * d0[0] + b1 * d1[0] + b2 * d2[0]
                    dvy = b0 * d0[1] + b1 * d1[1] + b2 * d2[1]
                    dtau = -(dqx * vx + dqy * vy + ex * dvx + ey * dvy) / h
                out_r[count] = j
                out_c[count] = col
                out_v[count] = -(nx * (dqx + vx * dtau) + ny * (dqy + vy * dtau))
                count += 1
    return out_r[:count], out_c[:count], out_v[:count]


def trace_normals(pts: FloatArray, closed: bool) -> FloatArray:
    """Unit normals of a trace (left of its direction), from its smoothed tangent."""
    return _unit_normals(polyline.first_derivative(pts, closed, 2.0))


def _unit_normals(d1: FloatArray) -> FloatArray:
    normals = np.column_stack([-d1[:, 1], d1[:, 0]])
    normals /= np.maximum(np.hypot(normals[:, 0], normals[:, 1]), 1e-12)[:, None]
    return normals


def open_trace_normals(pieces: list[FloatArray]) -> list[FloatArray]:
    """:func:`trace_normals` of each open piece, filtered in one call.

    Each piece goes into one array between copies of its end samples as wide as the filter
    (what the filter's ``nearest`` mode reads beyond an end), so every output sees the same
    inputs in the same order as the piece filtered alone: the same numbers (a test compares
    them), without a filter call's overhead per piece (~40 µs; the horse has 25 pieces).
    """
    if not pieces:
        return []
    sigma = 2.0  # trace_normals' scale, as first_derivative clamps it
    pad = int(4.0 * sigma + 0.5)  # the kernel's radius (polyline._kernel)
    parts, starts = [], []
    at = 0
    for p in pieces:
        parts.extend([np.repeat(p[:1], pad, axis=0), p, np.repeat(p[-1:], pad, axis=0)])
        starts.append(at + pad)
        at += len(p) + 2 * pad
    d1 = polyline.first_derivative(np.vstack(parts), False, sigma)
    normals = _unit_normals(d1)
    return [normals[s : s + len(p)] for s, p in zip(starts, pieces, strict=True)]


def _trial_options(family: str, opts: dict[str, Any]) -> dict[str, Any]:
    """Options of a trial refit (nudge, prune) for families other than κ: NUDGE_MAX_ITERATIONS."""
    if family == "kappa" and not opts:
        return opts
    cap = min(int(opts.get("max_iterations", NUDGE_MAX_ITERATIONS)), NUDGE_MAX_ITERATIONS)
    return {**opts, "max_iterations": cap}


def _nudge(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: list[int], closed: bool, family: str,
    opts: dict[str, Any], curve: Fitted, rounds: int, tolerance: float, check: FloatArray,
    measured: tuple[FloatArray, FloatArray], reach: float = np.inf,
) -> tuple[Fitted, FloatArray, tuple[FloatArray, FloatArray]]:  # fmt: skip
    """Move the input points off the trace along its normal where that brings the curve closer.

    A κ-curve through points on the trace bulges between them (each point is a curvature
    maximum, so the curve overshoots the trace on either side). Each round shifts every
    movable point (not an open piece's ends, not in a corner zone) by ``NUDGE_GAIN`` × the
    mean signed offset of the trace around it (from half-way to the previous point to half-way
    to the next), at most ``NUDGE_STEP`` px, and refits from the last solution; a round is kept
    only if the mean distance falls and the checked maximum stays within ``tolerance``. A
    point moves no farther than ``reach`` px from its traced sample (``NUDGE_REACH``).
    ``measured`` is :func:`nearest` of ``curve``. Returns the curve, the positions (``where``
    with the kept moves) and :func:`nearest` of the returned curve.
    """
    n = len(pts)
    ring = [idx[-1] - n, *idx, idx[0] + n] if closed else [idx[0], *idx, idx[-1]]
    centre, start, length = [], [], []
    for k, i in enumerate(idx):
        if (not closed and k in (0, len(idx) - 1)) or check[i] == 0.0:
            continue
        lo, hi = (ring[k] + i) // 2, (i + ring[k + 2]) // 2
        if not closed:
            lo, hi = max(lo, 0), min(hi, n - 1)
        centre.append(i)
        start.append(lo % n if closed else lo)
        length.append(hi - lo + 1)
    if not centre:
        return curve, where, measured
    windows = (np.asarray(centre, np.int64), np.asarray(start, np.int64), np.asarray(length, np.int64))
    at = np.asarray(idx, dtype=np.int64)
    d, off = measured
    best = float(np.abs(off).mean())
    pos = where.copy()
    opts = _trial_options(family, opts)
    for _ in range(rounds):
        trial = _nudged(pos, off, normals, *windows, closed, NUDGE_GAIN, NUDGE_STEP, pts, reach)
        try:
            fitted = _refit(trial[at], closed, family, opts, curve.state, fallbacks=False)
        except solver.SolverError:
            break
        if not fitted.diagnostics.converged:
            break
        d_t, off_t = nearest(fitted, pts, normals, idx)
        mean_t = float(np.abs(off_t).mean())
        if mean_t >= best or float((d_t * check).max()) > tolerance:
            break
        best, pos, curve, d, off = mean_t, trial, fitted, d_t, off_t
    return curve, pos, (d, off)


@njit(cache=True, error_model="numpy")
def _predicted(
    c: FloatArray, lam: FloatArray, t: FloatArray, dc: FloatArray, dl: FloatArray, dt: FloatArray, dx: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """The first-order prediction (c + dc·dx, λ + dλ·dx, t + dt·dx) of a κ solution after moves ``dx``.

    (c, λ, t) is the solution where the derivatives ``dc`` (q, n, 2), ``dl``, ``dt`` (q, n)
    were taken (:func:`solver.fitting.kappa_sensitivity`); λ and t are kept in [0, 1]. A
    polish's trial refit starts here instead of at the solution it moves from
    (:data:`POLISH_PREDICT`).
    """
    cp = c.copy()
    lp = lam.copy()
    tp = t.copy()
    n = c.shape[0]
    for j in range(dx.shape[0]):
        s = dx[j]
        if s == 0.0:
            continue
        for k in range(n):
            cp[k, 0] += s * dc[j, k, 0]
            cp[k, 1] += s * dc[j, k, 1]
            lp[k] += s * dl[j, k]
            tp[k] += s * dt[j, k]
    for k in range(n):
        lp[k] = min(max(lp[k], 0.0), 1.0)
        tp[k] = min(max(tp[k], 0.0), 1.0)
    return cp, lp, tp


@njit(cache=True, error_model="numpy")
def _normal_equations(
    r: IntArray, col: IntArray, v: FloatArray, res: FloatArray, q: int
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """JᵀJ (q × q) and Jᵀ res from a Jacobian's entries (row, column, value), grouped by row."""
    a = np.zeros((q, q))
    g = np.zeros(q)
    k = 0
    count = r.shape[0]
    while k < count:
        end = k
        while end < count and r[end] == r[k]:
            end += 1
        rk = res[r[k]]
        for i in range(k, end):
            ci, vi = col[i], v[i]
            g[ci] += vi * rk
            a[ci, ci] += vi * vi
            for j in range(i + 1, end):
                cj = col[j]
                if cj > ci:
                    a[ci, cj] += vi * v[j]
                else:
                    a[cj, ci] += vi * v[j]
        k = end
    for i in range(q):  # the lower triangle from the upper
        for j in range(i + 1, q):
            a[j, i] = a[i, j]
    return a, g


@njit(cache=True, error_model="numpy")
def _envelope(a: FloatArray) -> IntArray:
    """Per row i of a symmetric matrix, its first nonzero column (≤ i): the envelope of its Cholesky factor."""
    q = a.shape[0]
    first = np.empty(q, dtype=np.int64)
    for i in range(q):
        j = 0
        while j < i and a[i, j] == 0.0:
            j += 1
        first[i] = j
    return first


@njit(cache=True, error_model="numpy")
def _cholesky(a: FloatArray, shift: float, first: IntArray, low: FloatArray) -> bool:
    """Lower Cholesky factor of a + shift·I into ``low``; False if it is not positive definite.

    Only the envelope is computed (row i from column ``first[i]``, :func:`_envelope`), which
    the factor keeps: a long piece's normal equations are banded but for a closed curve's
    wrap-around rows, so this costs ~q·b² for bandwidth b, not q³/6.
    """
    q = a.shape[0]
    for i in range(q):
        fi = first[i]
        for j in range(fi, i + 1):
            lo = max(fi, first[j])
            v = a[i, j] + (shift if i == j else 0.0)
            for k in range(lo, j):
                v -= low[i, k] * low[j, k]
            if i == j:
                if not v > 0.0:
                    return False
                low[i, i] = math.sqrt(v)
            else:
                low[i, j] = v / low[j, j]
    return True


@njit(cache=True, error_model="numpy")
def _tr_step(a: FloatArray, g: FloatArray, radius: float, mu: float) -> tuple[FloatArray, float]:
    """The step p minimising gᵀp + ½ pᵀAp within |p| ≤ ``radius`` (A = JᵀJ ⪰ 0), and its μ.

    The Gauss–Newton step if it fits, else (A + μI)p = −g with μ > 0 found by Newton's
    iteration on 1/|p(μ)| = 1/radius (Nocedal & Wright, Algorithm 4.3) to within 10%,
    starting from ``mu`` (the previous step's). Compiled: the systems are small (two
    unknowns per point of a piece), and the factorisations' call overhead was most of it.
    """
    q = g.shape[0]
    low = np.zeros((q, q))
    first = _envelope(a)
    w = np.empty(q)
    step = np.zeros(q)
    top = 0.0
    for i in range(q):
        top = max(top, abs(a[i, i]))
    tiny = 1e-12 * top
    for attempt in range(2):
        if attempt == 1:
            mu = 0.0  # the carried μ overshot: start again from Gauss–Newton
        for _ in range(12):
            if not _cholesky(a, mu + tiny, first, low):
                mu = max(2.0 * mu, 1e-6 * top)
                continue
            for i in range(q):  # L w = −g
                v = -g[i]
                for k in range(first[i], i):
                    v -= low[i, k] * w[k]
                w[i] = v / low[i, i]
            step[:] = w  # Lᵀ p = w, column by column of L's rows
            for i in range(q - 1, -1, -1):
                step[i] /= low[i, i]
                for k in range(first[i], i):
                    step[k] -= low[i, k] * step[i]
            size = math.sqrt(np.sum(step * step))
            if size <= 1.1 * radius and (mu == 0.0 or size >= 0.9 * radius):
                return step, mu
            if size < 0.9 * radius and attempt == 0 and mu > 0.0:
                break  # too short with the carried μ: Gauss–Newton may fit
            for i in range(q):  # L u = p
                v = step[i]
                for k in range(first[i], i):
                    v -= low[i, k] * w[k]
                w[i] = v / low[i, i]
            mu = max(mu + (size / math.sqrt(np.sum(w * w))) ** 2 * (size - radius) / radius, 0.0)
        else:
            break
    size = math.sqrt(np.sum(step * step))
    if size > radius:
        step *= radius / size
    return step, mu


@njit(cache=True, error_model="numpy")
def _dot(a: FloatArray, b: FloatArray) -> float:
    """The dot product of ``a`` and ``b`` summed in order: the polish's one dot product, the same in Python and compiled code."""
    v = 0.0
    for i in range(a.shape[0]):
        v += a[i] * b[i]
    return v


@njit(cache=True, error_model="numpy")
def _matvec(a: FloatArray, b: FloatArray) -> FloatArray:
    """The product ``a @ b``, each row summed in order (see :func:`_dot`)."""
    out = np.empty(a.shape[0])
    for i in range(a.shape[0]):
        v = 0.0
        for j in range(a.shape[1]):
            v += a[i, j] * b[j]
        out[i] = v
    return out


@njit(cache=True, error_model="numpy")
def _lm_step(
    a: FloatArray, g: FloatArray, x: FloatArray, near_lower: FloatArray, near_upper: FloatArray, radius: float,
    mu: float,
) -> tuple[FloatArray, float, bool]:  # fmt: skip
    """One step of :func:`_box_lm` at ``x`` (JᵀJ ``a``, Jᵀr ``g``): the step, its μ, and whether to stop.

    Stop: a zero (or non-finite) Jacobian, nothing to go on. Variables held at the box by
    the gradient stay there; the step (:func:`_tr_step`) is over the others.
    """
    q = g.shape[0]
    step = np.zeros(q)
    top = 0.0
    for i in range(q):
        v = a[i, i]
        if v > top or np.isnan(v):
            top = v
    if not np.isfinite(top) or top <= 0.0:
        return step, mu, True
    for i in range(q):
        if not np.isfinite(g[i]):
            return step, mu, True
    free = np.empty(q, dtype=np.bool_)
    nfree = 0
    for i in range(q):
        free[i] = not ((x[i] >= near_upper[i] and g[i] < 0.0) or (x[i] <= near_lower[i] and g[i] > 0.0))
        nfree += free[i]
    if nfree == q:
        step, mu = _tr_step(a, g, radius, mu)
    elif nfree:
        at = np.flatnonzero(free)
        sub = np.empty((nfree, nfree))
        for i in range(nfree):
            for j in range(nfree):
                sub[i, j] = a[at[i], at[j]]
        part, mu = _tr_step(sub, g[at], radius, mu)
        step[at] = part
    return step, mu, False


@njit(cache=True, error_model="numpy")
def _lm_trial(
    x: FloatArray, step: FloatArray, lower: FloatArray, upper: FloatArray, xtol: float
) -> tuple[FloatArray, FloatArray, float, bool]:  # fmt: skip
    """:func:`_box_lm`'s trial: x + step clipped to the box, the step, its length, and whether it is short.

    Short: below ``xtol`` × (``xtol`` + |x|), where the iteration stops.
    """
    trial = np.minimum(np.maximum(x + step, lower), upper)
    s = trial - x
    size = math.sqrt(_dot(s, s))
    return trial, s, size, size <= xtol * (xtol + math.sqrt(_dot(x, x)))


@njit(cache=True, error_model="numpy")
def _lm_judge(
    a: FloatArray, g: FloatArray, s: FloatArray, size: float, cost: float, cost_t: float, radius: float, ftol: float
) -> tuple[float, bool, bool]:  # fmt: skip
    """:func:`_box_lm`'s verdict on a trial: the next radius, whether it is taken, whether to stop.

    The radius follows the gain ratio; a trial is taken when it lowers the cost, and the
    iteration stops after one whose decrease is below ``ftol`` × the cost.
    """
    predicted = -(2.0 * _dot(g, s) + _dot(s, _matvec(a, s)))
    rho = (cost - cost_t) / predicted if predicted > 0.0 else 0.0
    if rho < 0.25:
        radius = 0.25 * size
    elif rho > 0.75 and size >= 0.95 * radius:
        radius *= 2.0
    take = cost_t < cost
    return radius, take, take and cost - cost_t <= ftol * cost and rho > 0.25


def _box_lm(
    fun: Any, normal: Any, q: int, bound: float | tuple[FloatArray, FloatArray], max_nfev: int, xtol: float,
    ftol: float,
) -> FloatArray:  # fmt: skip
    """Minimise |fun(x)|² over the box |x_i| ≤ ``bound`` from x = 0: Levenberg–Marquardt (Moré's form).

    ``bound`` may instead be the box's (lower, upper) arrays, with lower ≤ 0 ≤ upper.

    ``normal(x, r)`` gives JᵀJ and Jᵀr at x (r = fun(x)); it is called only at taken points,
    right after ``fun`` there. Each step is the exact trust-region step of the quadratic
    model (:func:`_tr_step`, by Cholesky factorisations of the small q × q system) over the
    variables not held at the box (at a bound, with the gradient pushing out), clipped to
    the box; it is taken when it lowers the sum of squares. The radius starts at 1 and
    follows the gain ratio as in scipy's ``least_squares`` (``trf``), as do the stopping
    rules: ``max_nfev`` evaluations of ``fun``, a step below ``xtol`` × (``xtol`` + |x|), a
    relative decrease below ``ftol`` (with a gain ratio above ¼), or a vanishing JᵀJ. scipy's
    own trust-region steps, by LSMR for a sparse Jacobian (~20 products with J each, in Python)
    or an SVD of the tall J, cost more than the refits themselves on a 64-point piece.
    """
    if isinstance(bound, tuple):
        lower, upper = (np.asarray(b, dtype=np.float64) for b in bound)
    else:
        lower, upper = np.full(q, -bound), np.full(q, bound)
    near_upper = upper - 1e-9 * np.abs(upper)
    near_lower = lower + 1e-9 * np.abs(lower)
    x = np.zeros(q)
    r = fun(x)
    cost = _dot(r, r)
    nfev = 1
    a, g = normal(x, r)
    radius = 1.0
    mu = 0.0
    while nfev < max_nfev:
        step, mu, stop = _lm_step(a, g, x, near_lower, near_upper, radius, mu)
        if stop:
            break  # a zero Jacobian: nothing to go on
        trial, s, size, short = _lm_trial(x, step, lower, upper, xtol)
        if short:
            break
        r_t = fun(trial)
        nfev += 1
        cost_t = _dot(r_t, r_t)
        radius, take, small = _lm_judge(a, g, s, size, cost, cost_t, radius, ftol)
        if take:
            x, r, cost = trial, r_t, cost_t
            if small or nfev >= max_nfev:
                break
            a, g = normal(x, r)
    return x


def _polish(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: list[int], closed: bool, curve: Fitted,
    tolerance: float, check: FloatArray, measured: tuple[FloatArray, FloatArray], evals: int,
    jacobian: str = "implicit", method: str = "lm", reach: float = np.inf,
) -> tuple[Fitted, FloatArray, tuple[FloatArray, FloatArray]]:  # fmt: skip
    """Least-squares positions of a κ-curve's input points (see ``POLISH_MOVE``).

    No moved point may end farther than ``reach`` px from the trace: the curve passes
    through its points, so a point off the trace is the curve off it, which the samples'
    distances to the curve do not see. A solution that moves points beyond it is solved
    again with those points held where they are, and not kept if others then go beyond it
    (each polish moves a point at most ``POLISH_MOVE`` from where it is, and simplify's
    repeated passes had drifted a point of the junction sketch 4.3 px off its outline, a
    spike of the curve, in session 18).

    The residuals are the signed normal offsets of the checked traced samples from the
    curve, each projected exactly onto the segments around it; every evaluation is a warm
    refit (:func:`solver.fitting.refit_kappa`). The Jacobian (``jacobian="implicit"``) is
    exact and costs one factorisation: the solution's derivatives by the point moves come
    from the implicit function theorem (:func:`solver.fitting.kappa_sensitivity`), and each
    offset's from them and its moving nearest point (:func:`_offset_jacobian`). A singular
    Newton matrix gives a zero Jacobian, which ends the polish where it is. The steps are
    :func:`_box_lm`'s (``method="lm"``) on the normal equations, or (``method="trf"``, kept
    to compare with) scipy's ``least_squares``, which ``"2-point"`` always uses: finite
    differences grouped by the Jacobian's sparsity (a point acts on ``POLISH_REACH`` spans
    either side), one warm refit per group. The result is kept only if it lowers the
    squared offsets and keeps the checked maximum within ``tolerance``. Same arguments and
    returns as :func:`_nudge`.
    """
    if COMPILED_KAPPA and COMPILED_SIMPLIFY and jacobian == "implicit" and method == "lm":
        got = _polish_compiled(pts, normals, where, idx, closed, curve, tolerance, check, measured, evals, reach)
        if got is not None:
            return got
    from scipy.optimize import least_squares
    from scipy.sparse import coo_matrix, csr_matrix

    from solver.fitting import kappa_sensitivity, refit_kappa

    m = len(idx)
    movable = [k for k, i in enumerate(idx) if (closed or 0 < k < m - 1) and check[i] != 0.0]
    rows = np.flatnonzero(check > 0.0)
    if not movable or not len(rows) or curve.state is None:
        return curve, where, measured
    lo, hi = _windows(idx, len(pts), closed)
    lo, hi, at_pts, at_normals = lo[rows], hi[rows], pts[rows], normals[rows]
    mv = np.asarray(movable)
    base = np.array([where[i] for i in idx])
    nrm = normals[np.asarray(idx)[mv]]
    tan = np.column_stack([nrm[:, 1], -nrm[:, 0]])
    which = np.repeat(mv, 2)
    dirs = np.empty((2 * len(mv), 2))
    dirs[0::2], dirs[1::2] = nrm, tan  # x = (normal, tangent) amounts per movable point
    # each move's point's segment (a closed curve's point k is on segment k, an open one's on k − 1);
    # a long piece gets a sparse Jacobian (POLISH_DENSE), which least_squares solves by LSMR
    near = which - (0 if closed else 1)
    sparse = len(which) > POLISH_DENSE
    band = POLISH_REACH + 1 if sparse else len(which)  # the moves entered per row
    last = [curve.state]  # the state of the latest evaluation
    seen: list[Any] = [None]  # (x, controls, segments, parameters) of the latest evaluation
    # (x, state, derivatives) where the latest normal equations were taken: the trials' start
    # (POLISH_PREDICT), and every evaluation's (x, state), for the state where the solve ends
    taken: list[Any] = [None]
    states: list[tuple[FloatArray, Any]] = []
    start = measured[1][rows]
    failed = np.full(len(rows), 10.0 * (1.0 + float(np.abs(start).max())))

    def positions(x: FloatArray) -> FloatArray:
        p = base.copy()
        p[mv] += x[0::2, None] * nrm + x[1::2, None] * tan
        return p

    def fitted(x: FloatArray, warm: bool = True) -> Fitted | None:
        try:
            c = _refit(positions(x), closed, "kappa", {}, last[0] if warm else None)
        except solver.SolverError:
            return None
        return c if c.diagnostics.converged else None

    def residuals(x: FloatArray) -> FloatArray:
        # warm from the last evaluation: the finite differences around an iterate are 1e-4 px
        # from it, where Newton takes ~3 steps (from the polish's start, ~1 px away, 100s);
        # an LM trial from the prediction at the point its step was taken from
        seen[0] = None
        warm = last[0]
        if taken[0] is not None and POLISH_PREDICT:
            x0, s0, (dc, dl, dt) = taken[0]
            cp, lp, tp = _predicted(np.asarray(s0.controls, dtype=np.float64), np.asarray(s0.ratios, dtype=np.float64),
                                    np.asarray(s0.parameters, dtype=np.float64), dc, dl, dt, x - x0)  # fmt: skip
            warm = CurveState(closed=closed, controls=cp, ratios=lp, parameters=tp)
        got = refit_kappa(positions(x), closed, warm)
        if got is not None:
            ctrl, last[0], steps = got
            _count(steps)
        else:
            c = fitted(x, warm=False)  # the warm start has just failed
            if c is None or c.state is None:
                return failed
            ctrl, last[0] = c.controls, c.state
        _, off, seg, par = _project_local(ctrl, closed, lo, hi, at_pts, at_normals)
        seen[0] = (x.copy(), ctrl, seg, par)
        states.append((x.copy(), last[0]))
        return off

    def entries(x: FloatArray) -> tuple[IntArray, IntArray, FloatArray, Any]:
        if seen[0] is None or not np.array_equal(seen[0][0], x):
            residuals(x)  # least_squares asks for the Jacobian where it last evaluated; else refit
        r, col, v = np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)  # zero: ends the polish
        got = None
        if seen[0] is not None and last[0] is not None:
            got = kappa_sensitivity(positions(x), closed, last[0], which, dirs)
        if got is not None and seen[0] is not None and last[0] is not None:
            _, ctrl, seg, par = seen[0]
            r, col, v = _offset_jacobian(ctrl, closed, seg, par, at_pts, at_normals, last[0].controls,
                                         np.asarray(last[0].ratios, dtype=np.float64), got[0], got[1], near,
                                         band)  # fmt: skip
        return r, col, v, got

    def normal(x: FloatArray, res: FloatArray) -> tuple[FloatArray, FloatArray]:
        # summed row by row from the entries (a few per row for a long piece), dense or sparse:
        # the compiled polish's arithmetic (solver.raster.simplify_loop)
        r, col, v, got = entries(x)
        taken[0] = (x.copy(), last[0], got) if got is not None else None
        return _normal_equations(r, col, v, res, len(which))

    def exact(x: FloatArray) -> Any:
        shape = (len(rows), len(which))
        r, col, v, _ = entries(x)
        if sparse:
            return csr_matrix((v, (r, col)), shape=shape)
        out = np.zeros(shape)
        out[r, col] = v
        return out

    sparsity = None
    if jacobian != "implicit" and 2 * len(mv) > 4 * POLISH_REACH:
        # the sample in span k (between input points k and k+1) feels points k−R+1 … k+R
        span = np.searchsorted(np.asarray(idx), rows, side="right") - 1
        column = np.full(m, -1)
        column[mv] = np.arange(len(mv))
        r_list, c_list = [], []
        for shift in range(1 - POLISH_REACH, POLISH_REACH + 1):
            k = span + shift
            k = k % m if closed else k
            ok = (k >= 0) & (k < m)
            ok[ok] &= column[k[ok]] >= 0
            for part in (0, 1):
                r_list.append(np.flatnonzero(ok))
                c_list.append(2 * column[k[ok]] + part)
        r_all, c_all = np.concatenate(r_list), np.concatenate(c_list)
        sparsity = coo_matrix((np.ones(len(r_all)), (r_all, c_all)), shape=(len(rows), 2 * len(mv))).tocsr()
        sparsity.data[:] = 1.0
    def solve(lower: FloatArray, upper: FloatArray) -> FloatArray:
        taken[0] = None
        states.clear()
        if jacobian == "implicit" and method == "lm":
            x = _box_lm(residuals, normal, 2 * len(mv), (lower, upper), evals, POLISH_XTOL, POLISH_XTOL)
            if POLISH_PREDICT:
                # the refit of the solution starts at its own evaluation's state
                last[0] = next((s for at, s in reversed(states) if np.array_equal(at, x)), last[0])
            return x
        jac: Any = exact if jacobian == "implicit" else "2-point"
        # scipy wants the start strictly inside: a bound at 0 opens by a hair
        return np.asarray(least_squares(
            residuals, np.zeros(2 * len(mv)), jac=jac, jac_sparsity=sparsity,
            bounds=(np.minimum(lower, -1e-12), np.maximum(upper, 1e-12)), diff_step=1e-4, max_nfev=evals,
            xtol=POLISH_XTOL, ftol=POLISH_XTOL, tr_options={"maxiter": POLISH_LSMR_STEPS} if sparse else {},
        ).x)  # fmt: skip

    lower, upper = np.full(2 * len(mv), -POLISH_MOVE), np.full(2 * len(mv), POLISH_MOVE)
    x = solve(lower, upper)
    samples = np.asarray(idx)[mv]
    far = _trace_gaps(pts, positions(x)[mv], samples, closed) > reach
    if far.any():
        # once more with the points that went too far off the trace held where they are
        held = np.repeat(far, 2)
        lower[held] = upper[held] = 0.0
        last[0] = curve.state
        x = solve(lower, upper)
        if (_trace_gaps(pts, positions(x)[mv], samples, closed) > reach).any():
            return curve, where, measured
    best = fitted(x)
    if best is None:
        return curve, where, measured
    d, off = nearest(best, pts, normals, idx)
    if float((d * check).max()) > tolerance or float(np.sum(off[rows] ** 2)) >= float(np.sum(start**2)):
        return curve, where, measured
    out = where.copy()
    out[np.asarray(idx)] = positions(x)
    return best, out, (d, off)


def _polish_compiled(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: list[int], closed: bool, curve: Fitted,
    tolerance: float, check: FloatArray, measured: tuple[FloatArray, FloatArray], evals: int, reach: float,
) -> tuple[Fitted, FloatArray, tuple[FloatArray, FloatArray]] | None:  # fmt: skip
    """:func:`_polish` in one compiled call (:func:`solver.raster.simplify_loop.polish`), or None.

    None: the curve has no state the compiled code takes, or it met a refit the Python polish
    hands to :func:`solver.fit`; the Python polish then runs instead, as it would have.
    """
    from solver.raster import simplify_loop

    state = _kappa_state(curve, len(idx), closed)
    if state is None:
        return None
    status, kept, pos, ctrl, c, lam, t, d, off, steps = simplify_loop.polish(
        np.ascontiguousarray(pts), np.ascontiguousarray(normals), np.ascontiguousarray(where),
        np.asarray(idx, dtype=np.int64), closed, *state, np.ascontiguousarray(measured[1]), float(tolerance),
        np.ascontiguousarray(check, dtype=np.float64), int(evals), float(reach), _kappa_cfg(), POLISH_MOVE,
        POLISH_XTOL, POLISH_DENSE, POLISH_REACH,
    )  # fmt: skip
    if status != simplify_loop.DONE:
        return None
    _count(int(steps))
    if not kept:
        return curve, where, measured
    return _Quick(ctrl, CurveState(closed=closed, controls=c, ratios=lam, parameters=t), closed), pos, (d, off)


@njit(cache=True, error_model="numpy")
def _trace_gaps(pts: FloatArray, at: FloatArray, sample: IntArray, closed: bool) -> FloatArray:
    """Per point of ``at``: an upper bound on its distance from the trace ``pts``.

    The distance to the nearest of the 16 samples either side of the point's own traced
    sample ``sample`` (8 px at the traces' 0.5 px spacing; a polish moves a point at most
    1.5 px along each axis).
    """
    n = pts.shape[0]
    gap = np.empty(at.shape[0])
    for k in range(at.shape[0]):
        best = math.inf
        for w in range(-16, 17):
            j = sample[k] + w
            j = j % n if closed else min(max(j, 0), n - 1)
            best = min(best, math.hypot(pts[j, 0] - at[k, 0], pts[j, 1] - at[k, 1]))
        gap[k] = best
    return gap


def corner_position(
    pts: FloatArray, i: int, closed: bool, near: int, far: int, max_shift: float
) -> FloatArray:
    """The sharp corner behind a raster-rounded one: where the two sides' lines meet.

    Each side is the least-squares line through samples ``near``..``far`` away from ``i``;
    if they are nearly parallel or meet far from the trace, the traced sample is kept.
    """
    return np.asarray(corner_positions(pts, [i], closed, near, far, max_shift)[0], dtype=np.float64)


def corner_positions(
    pts: FloatArray, corners: list[int], closed: bool, near: int, far: int, max_shift: float
) -> FloatArray:
    """:func:`corner_position` of each of ``corners``, (k, 2), in one compiled pass.

    The same numbers as one :func:`polyline.meet` per corner (a test holds them to it bit for
    bit: each side's centroid summed in order as numpy's mean of its samples is, its direction
    from the same LAPACK SVD), each side stopping ``near`` samples short of the next corner
    along the trace: the two corners of a thin stroke's square end are closer than ``far`` (5
    px apart, ``far`` 9 px in the pipeline), and a side line fitted across the other corner put
    them 2.5 px off the ink. A side too short for that (under 3 samples) takes the samples more
    than ``near // 2`` from either corner, the middle of a square end, or nearer ones where that
    leaves under 3 (a 3.5–4.5 px end: its 3 or more middle samples). Compiled since session 39:
    numpy's per-call overhead (~90 µs for a glyph's corners) was ~5% of a page of glyph outlines.
    """
    at = np.asarray(corners, dtype=np.int64).reshape(-1)
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    out: FloatArray = _corner_positions(pts, at, closed, int(near), int(far), float(max_shift), _MEET_SIN)
    return out


#: :func:`polyline.crossing`'s bound for the corners' side lines (10°), as numpy computes it.
_MEET_SIN = float(np.sin(np.radians(10.0)))


@njit(cache=True, nogil=True)
def _side_line(pts: FloatArray, i: int, sign: int, start: int, reach: int, closed: bool) -> tuple[bool, float, float, float, float]:
    """The least-squares line of samples ``i + sign * (start..reach)``, as :func:`polyline.fit_line`.

    The samples wrap around a closed trace and stop at an open one's ends. Returns whether
    there are 3 or more, their centroid and the line's unit direction.
    """
    n = pts.shape[0]
    m = 0
    for s in range(start, reach + 1):
        j = i + sign * s
        if closed or 0 <= j < n:
            m += 1
    if m < 3:
        return False, 0.0, 0.0, 0.0, 0.0
    a = np.empty((m, 2))
    r = 0
    for s in range(start, reach + 1):
        j = i + sign * s
        if closed:
            j = j % n
        elif not 0 <= j < n:
            continue
        a[r, 0] = pts[j, 0]
        a[r, 1] = pts[j, 1]
        r += 1
    cx = 0.0
    cy = 0.0
    for r in range(m):  # numpy's mean over the samples (axis 0 of (m, 2)): summed in order, then divided
        cx += a[r, 0]
        cy += a[r, 1]
    cx /= m
    cy /= m
    for r in range(m):
        a[r, 0] -= cx
        a[r, 1] -= cy
    _, _, vt = np.linalg.svd(a, full_matrices=False)
    return True, cx, cy, vt[0, 0], vt[0, 1]


@njit(cache=True, nogil=True)
def _corner_positions(
    pts: FloatArray, corners: IntArray, closed: bool, near: int, far: int, max_shift: float, min_sin: float
) -> FloatArray:
    """:func:`corner_positions`' work: each corner where its two side lines cross.

    Where they do at an angle whose sine is ``min_sin`` or more, within ``max_shift`` of the
    corner's sample; elsewhere the sample itself.
    """
    n = pts.shape[0]
    k = corners.shape[0]
    order = np.sort(corners)
    out = np.empty((k, 2))
    for q in range(k):
        i = corners[q]
        out[q, 0] = pts[i, 0]
        out[q, 1] = pts[i, 1]
        rank = np.searchsorted(order, i, side="right") - 1  # (the last of equal ones, as a dict keeps it)
        line = np.empty(8)
        both = True
        for side in range(2):
            sign = -1 if side == 0 else 1
            start, reach = near, far
            if k > 1 and (closed or 0 <= rank + sign < k):
                other = order[(rank + sign) % k]
                gap = (sign * (other - i)) % n
                reach = min(far, gap - near)  # short of the neighbour's own rounding
                if reach - near < 2:
                    # a side too short for that (a thin stroke's square end): its middle, at
                    # least 3 samples of it where it has them (an end 3.5–4.5 px wide)
                    start = max(1, min(near // 2, (gap - 3) // 2))
                    reach = gap - start
            ok, cx, cy, dx, dy = _side_line(pts, i, sign, start, reach, closed)
            if not ok:
                both = False
                break
            line[4 * side], line[4 * side + 1], line[4 * side + 2], line[4 * side + 3] = cx, cy, dx, dy
        if not both:
            continue
        # polyline.crossing, number for number
        p0x, p0y, d0x, d0y, p1x, p1y, d1x, d1y = line[0], line[1], line[2], line[3], line[4], line[5], line[6], line[7]
        det = d0x * (-d1y) - d0y * (-d1x)
        if abs(det) < min_sin:
            continue
        rx = p1x - p0x
        ry = p1y - p0y
        t = (rx * (-d1y) - ry * (-d1x)) / det
        hx = p0x + t * d0x
        hy = p0y + t * d0y
        if not math.hypot(hx - pts[i, 0], hy - pts[i, 1]) > max_shift:
            out[q, 0] = hx
            out[q, 1] = hy
    return out


@njit(cache=True, nogil=True)
def _corner_roundings(pts: FloatArray, corners: IntArray, at: FloatArray, closed: bool, far: int) -> tuple[FloatArray, FloatArray]:
    """Each corner's distance from its moved position ``at`` to the trace within ``far`` samples, and cos(φ/2).

    φ is the corner's turn, measured between the directions from ``at`` to the samples ``far``
    before and after it (an open trace's ends where it stops sooner).
    """
    n = pts.shape[0]
    k = corners.shape[0]
    dist = np.empty(k)
    half = np.empty(k)
    for q in range(k):
        i = corners[q]
        vx, vy = at[q, 0], at[q, 1]
        lo, hi = i - far, i + far
        if not closed:
            lo, hi = max(lo, 0), min(hi, n - 1)
        best = math.inf
        for j in range(lo, hi):
            a, b = pts[j % n], pts[(j + 1) % n]
            ex, ey = b[0] - a[0], b[1] - a[1]
            ee = ex * ex + ey * ey
            t = 0.0 if ee <= 0.0 else min(max(((vx - a[0]) * ex + (vy - a[1]) * ey) / ee, 0.0), 1.0)
            best = min(best, math.hypot(a[0] + t * ex - vx, a[1] + t * ey - vy))
        dist[q] = best
        ux, uy = pts[lo % n, 0] - vx, pts[lo % n, 1] - vy
        wx, wy = pts[hi % n, 0] - vx, pts[hi % n, 1] - vy
        norm = math.hypot(ux, uy) * math.hypot(wx, wy)
        cos_interior = 1.0 if norm <= 0.0 else min(max((ux * wx + uy * wy) / norm, -1.0), 1.0)
        # the turn φ = π − the interior angle θ: cos(φ/2) = sin(θ/2) = √((1 − cos θ) / 2)
        half[q] = math.sqrt(0.5 * (1.0 - cos_interior))
    return dist, half


def _rounded(pts: FloatArray, corners: list[int], at: FloatArray, closed: bool, far: int,
             rounding: float, tolerance: float) -> npt.NDArray[np.bool_]:  # fmt: skip
    """Which of ``corners`` (moved to ``at``) the trace rounds by more than a raster corner (ROUNDED_CORNERS)."""
    dist, half = _corner_roundings(pts, np.asarray(corners, dtype=np.int64), np.ascontiguousarray(at), closed, far)
    excess = dist - rounding / np.maximum(half, 0.05)
    out: npt.NDArray[np.bool_] = excess > max(ROUND_EXCESS * tolerance, ROUND_EXCESS_MIN)
    return out


def _initial(n: int, closed: bool, salient: Salient, spacing: float, max_gap_px: float) -> list[int]:
    idx = sorted({int(i) for i in salient.index})
    if not closed:
        idx = sorted({0, n - 1, *idx})
    if closed and len(idx) < 3:
        # too few features (a circle, an ellipse): start from evenly spaced samples
        start = idx[0] if idx else 0
        idx = sorted({*idx, *((start + np.arange(4) * n // 4) % n).tolist()})
    # no span longer than max_gap_px: long spans give the first fit nothing to hold on to
    if not np.isfinite(max_gap_px):
        return idx
    step = max(2, int(max_gap_px / spacing))
    out: list[int] = []
    ring = [*idx, idx[0] + n] if closed else idx
    for a, b in zip(ring[:-1], ring[1:], strict=True):
        out.append(a)
        k = (b - a) // step
        out.extend(a + (b - a) * j // (k + 1) for j in range(1, k + 1))
    if not closed:
        out.append(ring[-1])
    return sorted({i % n for i in out})


def _straighten(
    pts: FloatArray, where: FloatArray, idx: list[int], spacing: float, corners: bool = False
) -> tuple[list[int], npt.NDArray[np.bool_]]:
    """Straight stretches of an open piece (see ``STRAIGHT_EPS``): points at their insets, on their lines.

    ``where`` is updated in place for the stretches' samples; the piece's ends keep theirs.
    A stretch that reaches an end gets its inset point there unless ``corners`` (a piece
    between corners: its ends are corners, or an open stroke's own end for the first and last
    piece of a centreline) and it ends within STRAIGHT_CORNER px of it (session 17, every such
    inset dropped, junctions 100 → 95 segments at 0.153 → 0.201 px: the curve from the last
    point before a stretch 6.5–7 px off its corner strayed more). Returns the input indices
    (inset points added, those inside a stretch dropped) and which samples lie strictly
    inside a stretch.
    """
    n = len(pts)
    straight = np.zeros(n, dtype=bool)
    inset = max(1, int(round(STRAIGHT_INSET / spacing)))
    near = int(STRAIGHT_CORNER / spacing) if corners else -1
    out = set(idx)
    runs = polyline.straight_runs(pts, STRAIGHT_EPS, int(STRAIGHT_MIN_PX / spacing))
    if JOIN_SIDES:
        runs = _sides_joined(pts, where, runs)
    for lo, hi, centre, direction in runs:
        a, b = max(lo + inset, 1), min(hi - inset, n - 2)
        if b - a < 2 * inset:
            continue
        if _polygon_side(where, n, lo, hi, centre, direction):
            continue  # a polygon's side: the line between its corners is the curve, no point needed
        inner = np.arange(a, b + 1)
        where[inner] = polyline.project(pts[inner], centre, direction)
        out -= set(range(a + 1, b))
        straight[a + 1 : b] = True
        out |= {j for j in (a, b) if min(j, n - 1 - j) > near}
    return sorted(out), straight


def _polygon_side(where: FloatArray, n: int, lo: int, hi: int, centre: FloatArray, direction: FloatArray) -> bool:
    """Whether the stretch ``lo``..``hi`` of an ``n``-sample piece is a polygon's side (STRAIGHT_PIECE, STRAIGHT_END)."""
    ends = where[[0, n - 1]] - centre
    off_line = np.abs(ends[:, 0] * direction[1] - ends[:, 1] * direction[0])
    return bool(hi - lo >= STRAIGHT_PIECE * (n - 1) and off_line.max() <= STRAIGHT_END)


def _sides_joined(
    pts: FloatArray, where: FloatArray, runs: list[tuple[int, int, FloatArray, FloatArray]]
) -> list[tuple[int, int, FloatArray, FloatArray]]:  # fmt: skip
    """``runs`` with two neighbours that meet joined where together they are a polygon's side (JOIN_SIDES)."""
    out: list[tuple[int, int, FloatArray, FloatArray]] = []
    n = len(pts)
    for run in runs:
        if out and run[0] <= out[-1][1] + 1 and polyline.within_chord(pts, out[-1][0], run[1], STRAIGHT_EPS):
            lo, hi = out[-1][0], run[1]
            centre, direction = polyline.fit_line(pts[lo : hi + 1])
            if _polygon_side(where, n, lo, hi, centre, direction):
                out[-1] = (lo, hi, centre, direction)
                continue
        out.append(run)
    return out


def _without(state: CurveState | None, k: int, closed: bool) -> CurveState | None:
    """A warm start for the curve without input point ``k``: its unknowns dropped, the rest kept."""
    if state is None:
        return None
    j = k if closed else k - 1
    if not 0 <= j < len(state.controls) or len(state.controls) < 2:
        return None
    keep = np.arange(len(state.controls)) != j
    return CurveState(closed=closed, controls=state.controls[keep], ratios=state.ratios[keep],
                      parameters=state.parameters[keep])  # fmt: skip


#: Removal trials per compiled call of :func:`_prune` when ``until`` is finite (the budget
#: is checked between calls; a compiled trial takes ~0.1–1 ms).
PRUNE_CHUNK = 16


def _prune(
    pts: FloatArray, where: FloatArray, idx: list[int], closed: bool, family: str, opts: dict[str, Any],
    tolerance: float, sharpness: FloatArray, check: FloatArray, keep: set[int] | None, curve: Fitted,
    d: FloatArray, state: Any, until: float = math.inf, memo: IntArray | None = None,
) -> tuple[Fitted, list[int], FloatArray, Any, bool]:  # fmt: skip
    """Drop points while the guarantee holds; the last value says whether ``until`` cut it short.

    For κ with its defaults the trials run compiled (:func:`solver.raster.simplify_loop.prune`,
    the same numbers), PRUNE_CHUNK at a time when ``until`` is finite; a trial the compiled
    code hands back runs here (:func:`_prune_trial`). ``memo`` (2, samples; −1: none) holds,
    per point, the neighbours it had when its trial was hopeless (:data:`PRUNE_HOPELESS`):
    with the same neighbours it is not tried again. ``_simplify`` keeps one over its passes.
    """
    if memo is None:
        memo = np.full((2, len(pts)), -1, dtype=np.int64)
    fixed = set(keep or ())
    if not closed:
        fixed |= {idx[0], idx[-1]}
    order = sorted((i for i in idx if i not in fixed), key=lambda i: float(sharpness[i]))
    normals = trace_normals(pts, closed)
    trial_opts = _trial_options(family, opts)
    compiled = COMPILED_KAPPA and COMPILED_SIMPLIFY and family == "kappa" and not opts
    at = 0
    while at < len(order):
        if compiled and (kappa := _kappa_state(curve, len(idx), closed)) is not None:
            from solver.raster import simplify_loop

            if time.perf_counter() > until:
                return curve, idx, d, state, True
            stop = len(order) if math.isinf(until) else min(len(order), at + PRUNE_CHUNK)
            outcome, at, changed, idx_c, where_c, ctrl, c, lam, t, d_c, steps = simplify_loop.prune(
                np.ascontiguousarray(pts), normals, np.ascontiguousarray(where), np.asarray(idx, dtype=np.int64),
                closed, np.asarray(order, dtype=np.int64), at, stop, np.ascontiguousarray(curve.controls), *kappa,
                np.ascontiguousarray(d), float(tolerance), np.ascontiguousarray(check, dtype=np.float64), _kappa_cfg(),
                PRUNE_NUDGE, PRUNE_MEAN, POLISH_EVALS, NUDGE_REACH * tolerance, POLISH_MOVE, POLISH_XTOL,
                POLISH_DENSE, POLISH_REACH, memo, PRUNE_HOPELESS,
            )  # fmt: skip
            _count(int(steps))
            if changed:
                where[:] = where_c
                idx, d = [int(i) for i in idx_c], d_c
                if len(idx) == 2 and not closed:
                    from solver.fitting import line_curve

                    curve = line_curve(where[idx])
                else:
                    curve = _Quick(ctrl, CurveState(closed=closed, controls=c, ratios=lam, parameters=t), closed)
                state = curve.state
            if outcome == simplify_loop.ENDED:
                break
            if outcome == simplify_loop.DONE:
                continue
        i = order[at]  # this trial in Python (a compiled one handed back, or not compiled at all)
        at += 1
        trial = [j for j in idx if j != i]
        if len(trial) < (3 if closed else 2):
            break
        from solver.raster.simplify_loop import _neighbours

        a, b = (int(v) for v in _neighbours(np.asarray(idx, dtype=np.int64), idx.index(i), closed))
        if memo[0, i] == a and memo[1, i] == b:
            continue  # hopeless with these very neighbours before (PRUNE_HOPELESS)
        if time.perf_counter() > until:
            return curve, idx, d, state, True
        got, near = _prune_trial(pts, normals, where, idx, trial, i, closed, family, opts, trial_opts, tolerance,
                                 check, curve, (a, b))  # fmt: skip
        if near > PRUNE_HOPELESS * tolerance:
            memo[0, i], memo[1, i] = a, b
        if got is not None:
            idx, curve, d = trial, got[0], got[1]
            state = curve.state
    return curve, idx, d, state, False


def _prune_trial(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: list[int], trial: list[int], i: int, closed: bool,
    family: str, opts: dict[str, Any], trial_opts: dict[str, Any], tolerance: float, check: FloatArray,
    curve: Fitted, around: tuple[int, int],
) -> tuple[tuple[Fitted, FloatArray] | None, float]:  # fmt: skip
    """One trial of :func:`_prune`: the curve without point ``i`` and its distances if kept (``where`` updated), else None.

    With it, the largest checked distance over the span the point leaves (``around``: its
    neighbours), before any polish (NaN where no curve came out).
    """
    try:
        fitted = _refit(np.array([where[j] for j in trial]), closed, family, trial_opts,
                        _without(curve.state, idx.index(i), closed), fallbacks=False)  # fmt: skip
    except solver.SolverError:
        return None, math.nan
    if not fitted.diagnostics.converged:
        return None, math.nan
    measured = nearest(fitted, pts, normals, trial)
    from solver.raster.simplify_loop import _span_samples

    span = _span_samples(around[0], around[1], len(pts))
    near = float((measured[0][span] * check[span]).max())
    worst = float((measured[0] * check).max())
    moved = where
    if tolerance < worst <= PRUNE_NUDGE * tolerance:
        # just over: a nudge of the remaining points may bring it back within tolerance
        if family == "kappa" and not opts:
            fitted, moved, measured = _polish(pts, normals, where, trial, closed, fitted, np.inf, check,
                                              measured, POLISH_EVALS, reach=NUDGE_REACH * tolerance)  # fmt: skip
        else:
            fitted, moved, measured = _nudge(pts, normals, where, trial, closed, family, opts, fitted, 1,
                                             tolerance, check, measured)  # fmt: skip
        worst = float((measured[0] * check).max())
    inside = measured[0][check > 0.0]
    mean = float(inside.mean()) if len(inside) else math.nan  # none checked: NaN, as the compiled trial's
    if worst <= tolerance and mean <= PRUNE_MEAN * tolerance:
        # kept: the curve without point i, through the (possibly polished) positions
        where[:] = moved
        return (fitted, measured[0]), near
    return None, near


#: Whether κ pieces (the defaults) refine in the compiled loop (:mod:`solver.raster.kappa_loop`);
#: False runs the Python loop, which gives the same numbers (a test compares them).
COMPILED_KAPPA = True
#: Whether ``simplify``'s removals and polishes of κ pieces run compiled
#: (:mod:`solver.raster.simplify_loop`; with COMPILED_KAPPA also on), each piece's on the fit
#: threads after its loop; False runs the Python code on the caller's thread, which gives the
#: same numbers (a test compares them; ``bench/vectorize.py`` times both).
COMPILED_SIMPLIFY = True
_KAPPA_CFG: FloatArray | None = None


@contextmanager
def python_code() -> Iterator[None]:
    """COMPILED_KAPPA and COMPILED_SIMPLIFY off within, restored after.

    The Python code then runs, as for a piece the compiled code hands back (the warm-up
    compiles its kernels so). Not for use beside vectorizes running on other threads.
    """
    global COMPILED_KAPPA, COMPILED_SIMPLIFY
    saved = COMPILED_KAPPA, COMPILED_SIMPLIFY
    COMPILED_KAPPA = COMPILED_SIMPLIFY = False
    try:
        yield
    finally:
        COMPILED_KAPPA, COMPILED_SIMPLIFY = saved


#: Threads that run the compiled κ loop of a path's pieces (between its corners) at once
#: (``KCURVE_FIT_THREADS``, at most the usable CPUs, :mod:`solver.cpus`; 1: one piece after the other). The loop
#: releases the GIL and each piece's work is its own, so the outputs are the same bit for bit
#: either way (a test compares them); what follows (settling, diagnostics) stays in order.
FIT_THREADS = max(1, min(int(os.environ.get("KCURVE_FIT_THREADS", "2")), usable_cpus()))
#: ... but a piece of fewer samples than THREAD_MIN_SAMPLES runs on the calling thread, when its
#: path is finished: its loop (~12 µs at 20 samples, ~140 at 60) costs less than handing it to a
#: fit thread and back, which also has that thread's Python (the loop's setting out and its
#: answer) contend for the GIL with the next path's detection. A page of 1,200 glyph outlines
#: (2,421 pieces, 99% of them under 80 samples; their loops ~0.2 s in all) took 3.0 s (3.6 s of
#: CPU) with every piece on the threads and 2.1 s (2.4 s of CPU) so (medians of 6 alternated
#: runs); the samples' outlines are within this machine's noise either way (40 alternated runs).
THREAD_MIN_SAMPLES = 80
_THREADS: ThreadPoolExecutor | None = None


def _forget_threads() -> None:
    """In a forked child: the parent's pool threads do not exist there; a new pool starts on use."""
    global _THREADS
    _THREADS = None


os.register_at_fork(after_in_child=_forget_threads)


def _kappa_cfg() -> FloatArray:
    """refit_kappa's options as the compiled loops take them (:func:`solver.raster.kappa_loop.config`)."""
    global _KAPPA_CFG
    from solver.raster import kappa_loop

    if _KAPPA_CFG is None:
        _KAPPA_CFG = kappa_loop.config()
    return _KAPPA_CFG


def _kappa_state(curve: Fitted, count: int, closed: bool) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """A κ-curve's state (c, λ, t) as the compiled simplify takes it, or None (the Python code's turn).

    None unless the curve has a state with one unknown per point of its ``count`` input
    points (refit_kappa's check: the compiled solves read that many unchecked).
    """
    state = curve.state
    if state is None or curve.controls.ndim != 3 or curve.controls.shape[1] != 3 or curve.basis is not None:
        return None
    k = count if closed else count - 2
    if not len(state.controls) == len(state.ratios) == len(state.parameters) == k:
        return None
    return (np.ascontiguousarray(state.controls, dtype=np.float64), np.ascontiguousarray(state.ratios, dtype=np.float64),
            np.ascontiguousarray(state.parameters, dtype=np.float64))  # fmt: skip


def _kappa_args(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: list[int], closed: bool, tolerance: float,
    max_rounds: int, sharpness: FloatArray, check: FloatArray, snap: int, straight: npt.NDArray[np.bool_] | None,
    polish: bool = False,
) -> tuple[Any, ...]:  # fmt: skip
    """The arguments of :func:`solver.raster.kappa_loop.refine` for one piece (see :func:`_refine`).

    ``polish``: the final polish follows the loop (:data:`FINAL_POLISH_EVALS`), which then
    makes no final nudges.
    """
    flags = straight if straight is not None else np.zeros(len(pts), dtype=np.bool_)
    return (pts, normals, where, np.asarray(idx, dtype=np.int64), closed, tolerance, max_rounds, sharpness, check,
            snap, flags, _stretches(straight, len(pts)), EARLY_FINAL, NUDGE_START, 0 if polish else NUDGE_FINAL,
            NUDGE_REACH * tolerance, NUDGE_GAIN, NUDGE_STEP, BEND_PROGRESS,
            PRUNE_MEAN * tolerance if LINE_DROP else -1.0, _kappa_cfg())  # fmt: skip


def _stretches(straight: npt.NDArray[np.bool_] | None, n: int) -> IntArray:
    """The straight stretches numbered 1, 2, … along the samples (0: not in one)."""
    run: IntArray = np.zeros(n, dtype=np.int64)
    if straight is not None and straight.any():
        run = np.cumsum(np.diff(straight.astype(np.int64), prepend=0) > 0, dtype=np.int64) * straight
    return run


def _refine_ahead(
    jobs: list[tuple[Any, ...] | None], simplify_until: float | None = None, polish_until: float | None = None,
) -> list[Future[tuple[Any, Any]] | None]:  # fmt: skip
    """:func:`_ahead` of each job (None: none), started on FIT_THREADS threads.

    The longest pieces start first; the caller takes each piece's result when it comes to
    that piece (settling the ones before it meanwhile). ``simplify_until``: simplify each
    piece there too, within that budget (None: no simplify); ``polish_until``: its final
    polish instead (:data:`FINAL_POLISH_EVALS`), unless past that instant.
    """
    global _THREADS

    if _THREADS is None:
        _THREADS = ThreadPoolExecutor(FIT_THREADS, thread_name_prefix="kcurve-fit")
    out: list[Future[tuple[Any, Any]] | None] = [None] * len(jobs)
    for k in sorted((k for k, job in enumerate(jobs) if job is not None), key=lambda k: -len(jobs[k][0])):  # type: ignore[index]
        out[k] = _THREADS.submit(_ahead, jobs[k], simplify_until, polish_until)  # type: ignore[arg-type]
    return out


def _ahead(job: tuple[Any, ...], simplify_until: float | None, polish_until: float | None = None) -> tuple[Any, Any]:
    """On a fit thread: the compiled κ loop of one piece, then its ``simplify`` or its final polish.

    Returns the loop's outcome (:func:`solver.raster.kappa_loop.refine`) and, where the piece
    came out within tolerance, what :func:`_refine` would have made of its curve (curve,
    indices, distances, stopped, positions, solver steps), or None: :func:`_simplify` with
    ``simplify_until`` given, else :func:`_final_polish` with ``polish_until`` given and not
    passed. The removals and polishes are compiled (:mod:`solver.raster.simplify_loop`,
    without the GIL) but for the trials they hand back; their answer is the same on any thread.
    """
    from solver.raster import kappa_loop

    outcome = kappa_loop.refine(*job)
    pts, normals, where, idx, closed, tolerance, _, sharpness, check = job[:9]
    if (simplify_until is None and polish_until is None) or outcome[0] != kappa_loop.DONE:
        return outcome, None
    moved = where.copy()
    curve, final, d = _compiled_curve(outcome, closed, moved)
    if float((d * check).max()) > tolerance:
        return outcome, None
    if simplify_until is None and polish_until is not None and time.perf_counter() > polish_until:
        return outcome, None
    tally = [0]
    token = _STEPS.set(tally)
    stopped = False
    try:
        if simplify_until is not None:
            curve, final, d, stopped = _simplify(pts, normals, moved, final, closed, "kappa", {}, tolerance,
                                                 sharpness, check, None, curve, d, curve.state, simplify_until)  # fmt: skip
        else:
            curve, d = _final_polish(pts, normals, moved, final, closed, curve, tolerance, check)
    finally:
        _STEPS.reset(token)
    return outcome, (curve, final, d, stopped, moved, tally[0])


def _final_polishes(family: str, opts: dict[str, Any], simplify: bool) -> bool:
    """Whether a piece's fit ends with the final polish (:data:`FINAL_POLISH_EVALS`) instead of the final nudges."""
    return FINAL_POLISH_EVALS > 0 and family == "kappa" and not opts and not simplify


def _final_polish(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: list[int], closed: bool, curve: Fitted,
    tolerance: float, check: FloatArray,
) -> tuple[Fitted, FloatArray]:  # fmt: skip
    """The final polish of a κ piece within tolerance (:data:`FINAL_POLISH_EVALS`): the curve and its distances.

    ``where`` receives the polished positions (each within NUDGE_REACH × tolerance of its
    traced sample, as a nudge's); the curve comes back unchanged where the polish would
    not lower the squared offsets or would leave the tolerance.
    """
    curve, moved, measured = _polish(pts, normals, where, idx, closed, curve, tolerance, check,
                                     nearest(curve, pts, normals, idx), FINAL_POLISH_EVALS,
                                     reach=NUDGE_REACH * tolerance)  # fmt: skip
    where[:] = moved
    return curve, measured[0]


def _compiled_curve(ahead: tuple[Any, ...], closed: bool, where: FloatArray) -> tuple[Fitted, list[int], FloatArray]:
    """The curve, indices and distances of a compiled κ loop's outcome (DONE); ``where`` receives its positions."""
    _, idx_a, where_a, d, ctrl, c, lam, t, _, _ = ahead
    where[:] = where_a
    final = [int(i) for i in idx_a]
    curve: Fitted
    if len(final) == 2 and not closed:
        from solver.fitting import line_curve

        curve = line_curve(where[final])
    else:
        curve = _Quick(ctrl, CurveState(closed=closed, controls=c, ratios=lam, parameters=t), closed)
    return curve, final, d


def _refine_compiled(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: list[int], closed: bool, tolerance: float,
    max_rounds: int, sharpness: FloatArray, check: FloatArray, snap: int, straight: npt.NDArray[np.bool_] | None,
    ahead: tuple[Any, ...] | None = None, polish: bool = False,
) -> tuple[Fitted, list[int], FloatArray, int] | None:  # fmt: skip
    """:func:`_refine`'s rounds and final nudges for κ in one compiled call, or None (the Python loop's turn).

    None when :data:`COMPILED_KAPPA` is off or the compiled loop met a refit that the Python
    loop would hand to :func:`solver.fit` (see :mod:`solver.raster.kappa_loop`); ``where``
    is then untouched. Otherwise ``where`` holds the nudged positions and the curve (as the
    Python loop's: a fast-path curve, or an open pair's line), the indices, distances and
    rounds come back. ``ahead``: the compiled loop's outcome for these arguments, already
    computed (:func:`_refine_ahead`); ``polish``: the final polish follows (no final nudges).
    """
    if not COMPILED_KAPPA:
        return None
    from solver.raster import kappa_loop

    if ahead is None:
        ahead = kappa_loop.refine(*_kappa_args(pts, normals, where, idx, closed, tolerance, max_rounds, sharpness,
                                               check, snap, straight, polish))  # fmt: skip
    if ahead[0] != kappa_loop.DONE:
        return None
    _count(int(ahead[9]))
    curve, final, d = _compiled_curve(ahead, closed, where)
    return curve, final, d, int(ahead[8])


def _off_the_lines(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: list[int], closed: bool, family: str,
    opts: dict[str, Any], tolerance: float, check: FloatArray, straight: npt.NDArray[np.bool_], curve: Fitted,
    d: FloatArray,
) -> tuple[list[int], Fitted, FloatArray]:  # fmt: skip
    """The points the rounds put on straight stretches dropped where the curve stays within bounds (LINE_DROP).

    All of them at once, else each in turn (a drop that keeps the bounds stays); each trial a
    cold refit through the other points, kept where its checked maximum stays within
    ``tolerance`` and the mean of its checked distances within PRUNE_MEAN × ``tolerance``.
    :func:`solver.raster.kappa_loop._off_the_lines` is this for κ, compiled (the same numbers).
    """
    on_line = [i for i in idx if straight[i]]
    if not on_line:
        return idx, curve, d

    def attempt(trial: list[int]) -> tuple[Fitted, FloatArray] | None:
        if len(trial) < (3 if closed else 2):
            return None
        try:
            fitted = _refit(np.array([where[i] for i in trial]), closed, family, opts, None)
        except solver.SolverError:
            return None
        if not fitted.diagnostics.converged:  # (κ's compiled solves converge, or hand the piece back)
            return None
        dist = nearest(fitted, pts, normals, trial)[0]
        inside = dist[check > 0.0]
        if not len(inside) or float((dist * check).max()) > tolerance:
            return None
        return (fitted, dist) if float(inside.mean()) <= PRUNE_MEAN * tolerance else None

    trial = [i for i in idx if not straight[i]]
    got = attempt(trial)
    if got is not None:
        return trial, *got
    if len(on_line) > 1:  # each alone (from the points kept so far)
        for i in on_line:
            trial = [j for j in idx if j != i]
            got = attempt(trial)
            if got is not None:
                idx, (curve, d) = trial, got
    return idx, curve, d


def _refine(
    pts: FloatArray, where: FloatArray, idx: list[int], closed: bool, family: str, opts: dict[str, Any],
    tolerance: float, max_rounds: int, sharpness: FloatArray, check: FloatArray, snap: int,
    notes: list[str], keep: set[int] | None = None, simplify: bool = False,
    straight: npt.NDArray[np.bool_] | None = None, until: float = math.inf, fit_until: float = math.inf,
    normals: FloatArray | None = None, ahead: tuple[Any, ...] | None = None,
    simplified: tuple[Any, ...] | None = None,
) -> tuple[Curve, list[int], FloatArray, int]:  # fmt: skip
    """Fit one piece (``pts`` its samples, ``idx`` its input samples), inserting until within tolerance.

    ``straight`` marks the samples inside straight stretches (:func:`_straighten`): where the
    curve strays there, a point goes into the bends next to the stretch instead (their
    sharpest sample away from existing points), not onto the line.

    With ``simplify``, input points are then dropped (least sharp first, one refit each)
    while the curve stays within tolerance: fewer segments for the same guarantee; past the
    :func:`time.perf_counter` instant ``until`` no removal or polish starts (a note says so).
    Past ``fit_until`` no point is inserted and no nudge made (a note says so: the curve
    may then stray beyond the tolerance). ``ahead``: the compiled κ loop's outcome for this
    piece, computed beforehand (:func:`_refine_ahead`; it then stands for the budget check),
    and ``simplified`` what ``simplify`` (or the final polish) made of its curve there (None:
    here). Without ``simplify`` a κ piece with the defaults ends with the final polish
    (:data:`FINAL_POLISH_EVALS`) instead of the final nudges.

    ``where`` overrides the position of input samples (corner points) and receives the nudged
    positions (:func:`_nudge`); ``check`` is 0 where the tolerance is not checked. Returns the
    curve, the final indices, distances, rounds.
    """
    n = len(pts)
    until = min(until, fit_until)  # no simplify past the fit's own budget either
    curve: Fitted | None = None
    d = np.zeros(n)
    if normals is None:
        normals = trace_normals(pts, closed)
    previous = idx
    rounds = 0
    last_state = None
    bent: dict[int, float] = {}  # stretch → its stray when bend points last went in for it
    quick = EARLY_FINAL and family == "kappa" and not opts
    polish = _final_polishes(family, opts, simplify)
    compiled = None
    if quick and (ahead is not None or time.perf_counter() <= fit_until):
        compiled = _refine_compiled(pts, normals, where, idx, closed, tolerance, max_rounds, sharpness, check, snap,
                                    straight, ahead, polish)  # fmt: skip
    if compiled is not None:
        curve, idx, d, rounds = compiled
        last_state = curve.state
    else:
        run = _stretches(straight, n)  # the straight stretches, numbered 1, 2, … (0: not in one)
        for rounds in range(1, max_rounds + 1):
            at = np.array([where[i] for i in idx])
            try:
                fitted = _refit(at, closed, family, opts, None)
            except solver.SolverError as exc:
                if curve is None:
                    raise
                notes.append(f"refit {rounds} failed ({exc}); the previous fit is kept")
                idx = previous
                break
            curve = fitted
            last_state = fitted.state
            measured = nearest(curve, pts, normals, idx)
            past = time.perf_counter() > fit_until
            if past and float((measured[0] * check).max()) > tolerance:
                d = measured[0]  # no insertion past the budget: this fit is the piece's
                if FIT_STOPPED not in notes:
                    notes.append(FIT_STOPPED)
                break
            if quick and float((measured[0] * check).max()) <= tolerance:
                # within tolerance as fitted: no insertion; the final nudges (bounded by the
                # tolerance) follow instead of this round's (see EARLY_FINAL)
                d = measured[0]
                break
            if not past and float((measured[0] * check).max()) <= NUDGE_START * tolerance:
                curve, moved, measured = _nudge(pts, normals, where, idx, closed, family, opts, curve, 1, np.inf,
                                                check, measured, NUDGE_REACH * tolerance)  # fmt: skip
                where[:] = moved
            d = measured[0]
            d_check = d * check
            ring = [*idx, idx[0] + n] if closed else idx
            spans = [np.arange(a + 1, b) % n for a, b in zip(ring[:-1], ring[1:], strict=True)]
            added: list[int] = []
            bend: dict[int, int] = {}  # span → the stretch whose stray it is to take
            stray: dict[int, tuple[float, int]] = {}  # stretch → its worst checked distance, sample
            for k, span in enumerate(spans):
                if len(span) < 1:
                    continue
                worst = int(np.argmax(d_check[span]))
                if d_check[span[worst]] <= tolerance:
                    continue
                if straight is not None and run[span[worst]]:
                    r = int(run[span[worst]])
                    if d_check[span[worst]] > stray.get(r, (0.0, 0))[0]:
                        stray[r] = (float(d_check[span[worst]]), int(span[worst]))
                    if (~straight[span]).any():
                        bend[k] = r
                    else:
                        near = [(k - 1) % len(spans), (k + 1) % len(spans)] if closed else [k - 1, k + 1]
                        bend.update(dict.fromkeys(near, r))
                    continue
                lo, hi = max(0, worst - snap), min(len(span), worst + snap + 1)
                added.append(int(span[lo + int(np.argmax(sharpness[span[lo:hi]]))]))
            # a stretch whose stray grew after the last bend points (BEND_PROGRESS) gets its point
            # on the line, at its worst sample, instead of more bend points
            stalled = {r for r, (v, _) in stray.items() if v > BEND_PROGRESS * bent.get(r, np.inf)}
            added.extend(stray[r][1] for r in stalled)
            bent = {r: v for r, (v, _) in stray.items() if r not in stalled}
            for k in sorted(bend):
                if not 0 <= k < len(spans) or straight is None or bend[k] in stalled:
                    continue
                span = spans[k]
                margin = 4 * snap  # away from the points at the span's ends
                span = span[margin : len(span) - margin]
                span = span[~straight[span]]
                if len(span):
                    added.append(int(span[int(np.argmax(sharpness[span]))]))
            if not added and float(d_check.max()) > tolerance:
                # no bend to add to: the worst sample gets its point after all (on the line)
                worst = int(np.argmax(d_check))
                if worst not in idx:
                    added.append(worst)
            if not added:
                break
            previous = idx
            idx = sorted({*idx, *added})
        else:
            # the rounds ran out with points just inserted: fit them and measure that curve (the
            # distances and the curve returned are then the same curve's, and the closest one)
            try:
                curve = _refit(np.array([where[i] for i in idx]), closed, family, opts, None)
                last_state = curve.state
                d = nearest(curve, pts, normals, idx)[0]
            except solver.SolverError as exc:
                notes.append(f"the last refit failed ({exc}); the previous fit is kept")
                idx = previous
        assert curve is not None
        if LINE_DROP and straight is not None and float((d * check).max()) <= tolerance and \
                time.perf_counter() <= fit_until:
            idx, curve, d = _off_the_lines(pts, normals, where, idx, closed, family, opts, tolerance, check, straight,
                                           curve, d)  # fmt: skip
            last_state = curve.state
        if not polish and float((d * check).max()) <= tolerance and time.perf_counter() <= fit_until:
            curve, moved, measured = _nudge(pts, normals, where, idx, closed, family, opts, curve, NUDGE_FINAL,
                                            tolerance, check, nearest(curve, pts, normals, idx),
                                            NUDGE_REACH * tolerance)  # fmt: skip
            where[:] = moved
            d = measured[0]
            last_state = curve.state
    if polish and float((d * check).max()) <= tolerance:
        if simplified is not None:  # polished on the fit's threads, from this very curve (_refine_ahead)
            curve, idx, d, _, moved, steps = simplified
            where[:] = moved
            _count(steps)
        elif time.perf_counter() <= fit_until:
            curve, d = _final_polish(pts, normals, where, idx, closed, curve, tolerance, check)
    if simplify and float((d * check).max()) <= tolerance:
        if simplified is not None:  # done on the fit's threads, from this very curve (_refine_ahead)
            curve, idx, d, stopped, moved, steps = simplified
            where[:] = moved
            _count(steps)
        else:
            curve, idx, d, stopped = _simplify(pts, normals, where, idx, closed, family, opts, tolerance, sharpness,
                                               check, keep, curve, d, last_state, until)  # fmt: skip
        if stopped and SIMPLIFY_STOPPED not in notes:
            notes.append(SIMPLIFY_STOPPED)
    return _settle(curve, np.array([where[i] for i in idx]), closed), idx, d, rounds


def _simplify(
    pts: FloatArray, normals: FloatArray, where: FloatArray, idx: list[int], closed: bool, family: str,
    opts: dict[str, Any], tolerance: float, sharpness: FloatArray, check: FloatArray, keep: set[int] | None,
    curve: Fitted, d: FloatArray, state: Any, until: float,
) -> tuple[Fitted, list[int], FloatArray, bool]:  # fmt: skip
    """``simplify`` of a piece within tolerance: removals (:func:`_prune`) and, for κ, polishes.

    Up to PRUNE_PASSES passes, each a round of removals then a polish of every point, while
    a pass still removes one. ``where`` receives the moved positions. Returns the curve, the
    indices, the distances and whether ``until`` stopped it.
    """
    polish = family == "kappa" and not opts
    stopped = False
    memo = np.full((2, len(pts)), -1, dtype=np.int64)  # the hopeless trials over the passes (PRUNE_HOPELESS)
    for step in range(PRUNE_PASSES if polish else 1):
        before = len(idx)
        curve, idx, d, state, stopped = _prune(pts, where, idx, closed, family, opts, tolerance, sharpness, check,
                                               keep, curve, d, state, until, memo)  # fmt: skip
        if stopped or not polish or (step and len(idx) == before):
            break
        if time.perf_counter() > until:  # the polish (and the passes after it) not started
            stopped = True
            break
        curve, moved, measured = _polish(pts, normals, where, idx, closed, curve, tolerance, check,
                                         nearest(curve, pts, normals, idx), POLISH_FINAL_EVALS,
                                         reach=NUDGE_REACH * tolerance)  # fmt: skip
        where[:] = moved
        d = measured[0]
        if float((d * check).max()) > tolerance:
            break
    return curve, idx, d, stopped


def fit_polyline(pts: FloatArray, closed: bool, salient: Salient, **options: Any) -> FittedPath:
    """Fit ``pts`` (uniform ``spacing``) through its salient points; see the module docstring.

    The pieces between corners are open curves fitted (and refined) independently: a
    piece that is within tolerance is not refitted when another one is. ``options``: the
    keywords of :func:`start_polyline` (``spacing`` required).
    """
    return start_polyline(pts, closed, salient, **options).finish()


class StartedFit:
    """A :func:`fit_polyline` whose pieces' compiled loops are running (:func:`start_polyline`)."""

    def __init__(self, steps: Generator[None, None, FittedPath]) -> None:
        self._steps = steps
        self._tally = [0]
        self._run()

    def _run(self) -> FittedPath | None:
        """The fit's next stretch of work, its solver steps counted for this path."""
        token = _STEPS.set(self._tally)
        try:
            next(self._steps)
        except StopIteration as done:
            fp: FittedPath = done.value
            fp.iterations = self._tally[0]
            return fp
        finally:
            _STEPS.reset(token)
        return None

    def finish(self) -> FittedPath:
        """The fitted path (its pieces' loops waited for, then settled in order)."""
        fp = self._run()
        assert fp is not None, "a fit yields once, after starting its pieces"
        return fp


def start_polyline(
    pts: FloatArray,
    closed: bool,
    salient: Salient,
    *,
    spacing: float,
    family: str = "kappa",
    family_options: dict[str, Any] | None = None,
    tolerance: float = 0.5,
    max_rounds: int = 12,
    sharpness: FloatArray | None = None,
    corner_zone: float = 3.0,
    max_corner_shift: float = 2.5,
    simplify: bool = False,
    simplify_until: float = math.inf,
    fit_until: float = math.inf,
    corner_kept: Callable[[FloatArray], npt.NDArray[np.bool_]] | None = None,
    corner_rounding: float | None = None,
) -> StartedFit:
    """:func:`fit_polyline` up to where its pieces' compiled κ loops run on the fit's threads.

    :meth:`StartedFit.finish` does the rest. Meanwhile the caller may start the next path,
    so that its preparation (in Python, holding the GIL) overlaps this one's loops (compiled,
    without it): :func:`solver.raster.pipeline.vectorize` does. With FIT_THREADS 1 nothing
    runs in between; the answer is the same either way.

    ``corner_kept``: given the corners' moved positions (k, 2), which of them may stay there
    (the others stay at their trace samples); None: all. ``corner_rounding`` (px; outlines:
    ``pipeline.corner_rounding``): how far, × cos(φ/2), the trace passes a raster-sharp
    corner's vertex; a corner rounded farther is fitted as a smooth point (ROUNDED_CORNERS).
    None: no such test.
    """
    return StartedFit(_fit_polyline(pts, closed, salient, spacing=spacing, family=family,
                                    family_options=family_options, tolerance=tolerance, max_rounds=max_rounds,
                                    sharpness=sharpness, corner_zone=corner_zone, max_corner_shift=max_corner_shift,
                                    simplify=simplify, simplify_until=simplify_until, fit_until=fit_until,
                                    corner_kept=corner_kept, corner_rounding=corner_rounding))  # fmt: skip


def _threaded(family: str, opts: dict[str, Any]) -> bool:
    """Whether a path's pieces go to the fit's threads (:func:`_refine_ahead`): κ with its defaults."""
    return FIT_THREADS > 1 and COMPILED_KAPPA and EARLY_FINAL and family == "kappa" and not opts


def _fit_polyline(
    pts: FloatArray, closed: bool, salient: Salient, *, spacing: float, family: str,
    family_options: dict[str, Any] | None, tolerance: float, max_rounds: int, sharpness: FloatArray | None,
    corner_zone: float, max_corner_shift: float, simplify: bool, simplify_until: float, fit_until: float,
    corner_kept: Callable[[FloatArray], npt.NDArray[np.bool_]] | None = None, corner_rounding: float | None = None,
) -> Generator[None, None, FittedPath]:  # fmt: skip
    """:func:`fit_polyline`'s work (the caller counts the solver steps), in two stretches.

    It yields once, when its pieces' compiled loops are started (:func:`_refine_ahead`, if
    they go to the threads), and returns the fitted path when resumed.
    """
    n = len(pts)
    given = {
        int(i): (k, float(s)) for i, k, s in zip(salient.index, salient.kind, salient.score, strict=True)
    }
    perim = polyline.perimeter(pts, closed)
    if sharpness is None:
        sharpness = np.abs(polyline.curvature(pts, closed, SHARP_SIGMA / spacing))
    snap = max(1, int(round(SNAP / spacing)))
    opts = dict(family_options or {})
    # εκ-curves at a = 2/3 (the default, and all that vectorize offers) are the κ-curves
    # themselves (``EPSILON_AS_KAPPA``): fitted by the κ loop, returned as the εκ solve
    elevate = EPSILON_AS_KAPPA and family == "epsilon" and not opts
    if elevate:
        family = "kappa"
    # corners: at the meeting point of their sides; the rounded trace next to them (within
    # ``corner_zone`` px) is left out of the tolerance check (not of the reported errors)
    zone = max(2, int(round(corner_zone / spacing)))
    corner_idx = sorted(int(i) for i, k in zip(salient.index, salient.kind, strict=True) if k == CORNER)
    if not closed:
        corner_idx = [i for i in corner_idx if 0 < i < n - 1]
    where = pts.copy()
    check = np.ones(n)
    notes: list[str] = []
    # the pieces go to the fit's threads with their simplify too (_refine's budget: the sooner)
    ahead_until = min(simplify_until, fit_until) if simplify and COMPILED_SIMPLIFY else None
    polish = _final_polishes(family, opts, simplify)  # each piece's final polish (on the threads too)
    polish_until = fit_until if polish and COMPILED_SIMPLIFY else None
    if corner_idx:
        moved = corner_positions(pts, corner_idx, closed, zone, 3 * zone, max_corner_shift)
        if corner_kept is not None:
            moved = np.where(np.asarray(corner_kept(moved), dtype=bool)[:, None], moved, pts[corner_idx])
        where[corner_idx] = moved
        if ROUNDED_CORNERS and corner_rounding is not None:
            rounded = _rounded(pts, corner_idx, moved, closed, 3 * zone, corner_rounding, tolerance)
            if rounded.any():
                smooth = [i for i, r in zip(corner_idx, rounded, strict=True) if r]
                for i in smooth:  # a smooth point at its trace sample, kept as the κ piece's input point
                    where[i] = pts[i]
                    given[i] = (CURVATURE_MAX, given[i][1])
                corner_idx = [i for i, r in zip(corner_idx, rounded, strict=True) if not r]
                notes.append(f"{len(smooth)} corner{'s' if len(smooth) > 1 else ''} the image rounds (its trace "
                             "passes the sides' meeting point farther than a raster corner's) fitted as smooth points")  # fmt: skip
    for i in corner_idx:
        j = i + np.arange(-zone, zone + 1)
        check[(j % n) if closed else j[(j >= 0) & (j < n)]] = 0.0
    curves: list[Curve] = []
    final: list[int] = []
    dist = np.zeros(n)
    rounds = 0
    peaks: list[bool | None] = []
    if not corner_idx:
        idx = _initial(n, closed, salient, spacing, max_gap_px=max(perim / 4.0, 8.0) if closed else np.inf)
        idx, straight = _straighten(pts, where, idx, spacing)
        normals = trace_normals(pts, closed)
        started = (
            _refine_ahead([_kappa_args(pts, normals, where, idx, closed, tolerance, max_rounds, sharpness, check,
                                       snap, straight, polish)], ahead_until, polish_until)[0]  # fmt: skip
            if _threaded(family, opts) and n >= THREAD_MIN_SAMPLES and time.perf_counter() <= fit_until
            else None
        )
        yield
        got = started.result() if started is not None else (None, None)
        curve, idx, dist, rounds = _refine(pts, where, idx, closed, family, opts, tolerance, max_rounds,
                                           sharpness, check, snap, notes, simplify=simplify,
                                           straight=straight, until=simplify_until, fit_until=fit_until,
                                           normals=normals, ahead=got[0], simplified=got[1])  # fmt: skip
        if elevate:
            curve = _elevated(curve, dist, notes)
        curves, final = [curve], idx
        flags = _peak_flags(curve, len(idx))
        peaks = flags if closed else [None, *flags[1:-1], None]
    else:
        cuts = corner_idx if closed else [0, *corner_idx, n - 1]
        bounds = [(cuts[k], cuts[k + 1]) for k in range(len(cuts) - 1)]
        if closed:
            bounds.append((cuts[-1], cuts[0] + n))
        # the salient samples other than corners, which become a piece's inner points
        inner = np.zeros(n, dtype=bool)
        inner[list(given)] = True
        inner[corner_idx] = False
        spans = [np.arange(a, b + 1) % n if closed else np.arange(a, b + 1) for a, b in bounds]
        piece_normals = open_trace_normals([pts[span] for span in spans])
        pieces = []
        for (a, b), span in zip(bounds, spans, strict=True):
            local = [0, *(np.flatnonzero(inner[span[1:-1]]) + 1).tolist(), b - a]
            if a % n == b % n and len(local) < 4:
                local += [(b - a) // 3, 2 * (b - a) // 3]  # one corner on a loop: ends coincide
            sub_pts, sub_where = pts[span], where[span]
            local, straight = _straighten(sub_pts, sub_where, sorted(set(local)), spacing, corners=True)
            pieces.append((sub_pts, sub_where, local, straight, sharpness[span], check[span]))
        # the compiled κ loop of every piece at once (FIT_THREADS); the fit's budget is checked
        # as they start, all together here (one after the other, _refine checks it for each)
        ahead: list[Future[tuple[Any, Any]] | None] = [None] * len(pieces)
        if _threaded(family, opts):
            ahead = _refine_ahead([
                _kappa_args(p, piece_n, w, loc, False, tolerance, max_rounds, sh, ch, snap, st, polish)
                if len(p) >= THREAD_MIN_SAMPLES and time.perf_counter() <= fit_until else None
                for (p, w, loc, st, sh, ch), piece_n in zip(pieces, piece_normals, strict=True)
            ], ahead_until, polish_until)  # fmt: skip
        yield
        for span, piece_n, piece, done in zip(spans, piece_normals, pieces, ahead, strict=True):
            sub_pts, sub_where, local, straight, sub_sharp, sub_check = piece
            got = done.result() if done is not None else (None, None)
            curve, loc, d, r = _refine(sub_pts, sub_where, local, False, family, opts, tolerance,
                                       max_rounds, sub_sharp, sub_check, snap, notes,
                                       simplify=simplify, straight=straight, until=simplify_until,
                                       fit_until=fit_until, normals=piece_n, ahead=got[0],
                                       simplified=got[1])  # fmt: skip
            if elevate:
                curve = _elevated(curve, d, notes)
            where[span[1:-1]] = sub_where[1:-1]  # the nudged positions (the piece's ends stay)
            curves.append(curve)
            final.extend(int(span[j]) for j in loc[:-1])
            peaks.extend([None, *_peak_flags(curve, len(loc))[1:-1]])  # the piece's start: a corner or an end
            dist[span] = d
            rounds = max(rounds, r)
        if not closed:
            final.append(n - 1)
            peaks.append(None)
    kinds, scores, inserted = [], [], []
    for pos, i in enumerate(final):
        if i in given:
            k, s = given[i]
            kinds.append(k)
            scores.append(s)
            inserted.append(False)
        else:
            end = not closed and pos in (0, len(final) - 1)
            kinds.append(ENDPOINT if end else CURVATURE_MAX)
            scores.append(1.0 if end else 0.0)
            inserted.append(not end)
    max_err = float(dist.max()) if n else 0.0
    checked = float((dist * check).max()) if n else 0.0
    return FittedPath(
        curves=curves, closed=closed, index=np.asarray(final, np.int64), kind=kinds, score=np.asarray(scores),
        inserted=inserted, peak=peaks, position=where[np.asarray(final, np.int64)], rounds=rounds, max_error=max_err,
        mean_error=float(dist.mean()) if n else 0.0, within_tolerance=checked <= tolerance, notes=notes,
        svg_tolerance=SVG_SHARE * tolerance, simplify_stopped=SIMPLIFY_STOPPED in notes,
        fit_stopped=FIT_STOPPED in notes,
    )  # fmt: skip
