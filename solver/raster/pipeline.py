"""Raster sketch to fitted curves: the stages, per-stage timings, JSON and SVG.

``vectorize(gray, options)`` takes an 8-bit gray image (ink dark) and returns a JSON-ready
dict: ``paths`` (each with its kind, closed flag, salient points, segments and
diagnostics), ``svg`` (a document in image coordinates: outlines filled even-odd, so holes
stay holes; centrelines stroked with their measured width), ``junctions`` and ``timings``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from solver.diagnostics import measure_joins
from solver.errors import SolverError
from solver.export.svg import number
from solver.fitting import LINE_NOTE
from solver.points import FloatArray
from solver.raster import binarize, centerline, fit, outline, salient
from solver.raster.fit import FittedPath, StartedFit, start_polyline

#: ``ink: auto`` takes the ink to be light when more than this share of the image's border
#: pixels would be ink if it were dark: the border shows the ground (a drawing that runs off
#: every edge of its image is the exception, and is what ``ink: dark`` / ``light`` are for).
BORDER_INK = 0.5
#: ``family: rational`` fits the traced pieces with the clamped weight rule at this tension μ
#: (eq. 6.8), not at the rule's own μ = 1. At μ = 1 a traced outline puts most segments next
#: to their circle weight, where |κ| is nearly constant along the segment and the vertex
#: condition hardly depends on t: the solves crawl (200 random stars: median 1,058
#: iterations at μ = 1) or end with the maxima off the points and are retried at 1.1, and
#: the refinement loop makes dozens of them per piece. Measured (session 10, outline mode):
#: sk_horse 50 → 2.5 s, syn_wobbly_loop 300 → 1.4 s (with fit's warm start going cold instead
#: of to the least-squares fallback), three synthetic sketches 35 / 17 / 13 → 0.4 / 0.1 /
#: 0.3 s, every path within tolerance, SVG segments fewer or about equal (the rational
#: segments' cubic approximations), mean boundary error within ±0.04 px. A traced
#: outline is no exact circle, so the exact circles that μ = 1 gives a designer's points
#: have nothing to reproduce here; the weights stay the rule's, 1% stiffer, and each path
#: says so in a note. (``/v1/curves`` keeps μ = 1.)
RATIONAL_TENSION = 1.01
#: … and at most this many Newton steps per solve (the default is 5,000). Traced pieces whose
#: solve converges at that tension take at most ~700 (sample images and 700 fuzzed images,
#: measured in session 15); one that has not converged by 1,000 does not, and goes up the
#: tension steps sooner: a fuzzed 23 × 80 sketch 3.6 → 0.9 s, the samples' output unchanged.
RATIONAL_MAX_ITERATIONS = 1000
RATIONAL_OPTIONS = {"tension": RATIONAL_TENSION, "max_iterations": RATIONAL_MAX_ITERATIONS}
#: ``epsilon-trig``: at most this many steps per solve (the default is 5,000). Traced pieces
#: whose solve converges take at most ~300 (the samples at 1, 0.5 and 0.25 px, fuzzed
#: checkerboards: session 19); one that has not by then runs out (the basis has no solution
#: near its points; 5,000 steps and the fallbacks took ~2 s on an 80-point piece) and the
#: loop goes on with its next round's points, as it did after 5,000. The samples' outputs at
#: 1 and 0.5 px are the same to the SVG's last digit; a fuzzed checkerboard's centrelines at
#: 0.29 px: 40,379 → 11,984 steps, 25 → 11.5 s.
TRIG_MAX_ITERATIONS = 1000
#: An outline's trace takes its component's width capped at this (px): beyond it the
#: detection scale no longer depends on the width.
OUTLINE_WIDTH_CAP = 10.0
#: An outline's trace is smoothed (after its sub-pixel search and resampling) with a Gaussian
#: of TRACE_SMOOTHING px along it (TRACE_SMOOTHING_BINARY on two-level images, whose
#: boundaries are pixel staircases), but at most TRACE_SMOOTHING_WIDTH × its component's
#: inscribed width: smoothing shrinks a closed trace where it turns (by ~σ²/2r at a radius r),
#: and on ink a few pixels wide the turns are a pixel or two across (session 40: a page of
#: Hershey text, strokes 2.3 px, its trace's IoU against the ink 0.796 → 0.848 anti-aliased,
#: 0.630 → 0.970 two-level). The learned model trains on the pipeline's traces, so it was
#: retrained with the bound (``scripts/train_salient.py``).
TRACE_SMOOTHING = 0.8
TRACE_SMOOTHING_BINARY = 1.5
TRACE_SMOOTHING_WIDTH = 0.2
#: A path's corners, on ink a few pixels wide: a corner moves to where its two sides' lines
#: meet (the trace rounds it) by at most CORNER_SHIFT_WIDTH × the path's width (otherwise
#: 2.5 px, or the corner zone), and the trace within CORNER_ZONE_WIDTH × the width of it
#: (otherwise 3 px) is left out of the tolerance check. On glyphs with 2.3 px strokes the
#: sides of a turn rounded over a pixel or two met up to 2.5 px off, past the stroke's other
#: edge, and 3 px either side of each corner left most of a small counter's trace unchecked
#: (session 41, outlines only, the bench's page of Hershey text with the ink-side sub-pixel search: segments /
#: IoU / mean boundary px 7,620 / 0.783 / 0.219 → 8,207 / 0.825 / 0.196 anti-aliased, 7,936 /
#: 0.855 / 0.208 → 8,978 / 0.889 / 0.176 two-level; the shift bound alone 7,753 / 0.808 /
#: 0.207). Components 6 px wide and more are not affected.
CORNER_SHIFT_WIDTH = 0.5
CORNER_ZONE_WIDTH = 1.0
#: ``auto`` classifies a component by its skeleton (:func:`is_stroke`); scikit-image's
#: thinning takes one pass over the component's box per pixel of its half-width, so a thick
#: filled shape costs the most (a 1312 × 1600 upscaled horse: 1.3 s of a 1.8 s vectorize, its
#: outline mode 0.6 s). A component whose largest inscribed radius is at least 2 ×
#: COARSE_RADIUS px is first classified on a copy reduced by f = ⌊radius / COARSE_RADIUS⌋
#: (its skeleton's distances × f): where that copy's statistics fail the stroke test by
#: COARSE_MARGIN (width above 1.25 × 8% of the size, or p90 above 1.25 × 2.5 × the median),
#: its median width is resolved by COARSE_MIN_WIDTH reduced pixels (if not, once more at a
#: reduction that resolves it with 25% to spare, where that is still 2 or more) and is at least
#: COARSE_MARGIN × OUTLINE_WIDTH_CAP (so the trace's width is the cap either way), it is an
#: outline without the full skeleton. Anything closer to the rule's thresholds gets the full
#: skeleton as before. Measured (session 27) on the samples and 200 synthetic sketches (seeds
#: 500–699), each at 1×, 2×, 3× and 4×: 840 components, 452 decided on the reduced copy, every
#: one as the full skeleton decides it (another 440, seeds 300–399: 228, also with a margin of
#: 1.1); the reduced copies took 0.8 s in all, the full skeletons 34.3 s. syn_star_filled: 15 →
#: 1.4 ms, 4× upscaled 782 → 6.5 ms. The horse stays on the full skeleton (its p90 is 1.19 × the
#: evenness bound, within the margin), its reduced copies 1.3 ms more than the skeleton's 10.3.
COARSE_RADIUS = 12.0
COARSE_MARGIN = 1.25
COARSE_MIN_WIDTH = 8.0
#: … and where the copy leaves it within the margin but the full skeleton would cost more than
#: CLASSIFY_PIXEL_PASSES (``VectorizeOptions.thinning_budget``, the service's
#: ``KCURVE_THINNING_BUDGET``; the component's largest inscribed radius × its box's pixels: the
#: thinning's passes × their size, ~2.2–2.5 ns each here, so ~3–4 s), the copy decides by the
#: rule itself (no margin; its median width resolved by BUDGET_MIN_WIDTH reduced pixels: the
#: copies' p90 of the horse shrinks towards the median as they coarsen, 1.19 × the bound in full,
#: 1.11–1.13 at 10–15 reduced pixels, 1.00–1.05 at 8) when it finds an outline, and the
#: component's paths say so in a note
#: (:data:`COARSE_NOTE`): a 10× upscaled horse (13 MP, within the 16 MP image limit) spent 15 s
#: in its skeleton, the request timeout's 20 s with the fit; its copy says outline as its skeleton
#: does. A copy that finds a stroke still gets the full skeleton, which its centreline trace needs.
#: Without the margin, on 440 components (seeds 300–399 at 1×–4×) the copies decided 201, each as
#: the full skeleton does.
CLASSIFY_PIXEL_PASSES = 1.5e9
THINNING_PASS_SECONDS = 2.5e-9
BUDGET_MIN_WIDTH = 16.0
COARSE_NOTE = ("auto mode classified this component as an outline on a reduced copy: its width statistics "
               "are within 25% of the stroke rule's bounds, where its full skeleton decides, and that skeleton "
               "would have taken ~{seconds:.0f} s; mode=outline or mode=centerline decides it for certain")  # fmt: skip
#: ``auto`` on more than one core (``fit.FIT_THREADS`` > 1): a component that a reduced copy
#: does not decide and whose inscribed radius is at least this (px; the copies start at 2 ×
#: COARSE_RADIUS) is thinned on a thread of its own (:func:`_classify_pool`) while the image is
#: traced and fitted as if the full skeleton had called it an outline of at least
#: OUTLINE_WIDTH_CAP px (what such thick components nearly always are: the horse). Before
#: the first path is finished :func:`vectorize` checks the guess (:meth:`Components.confirm`);
#: where it was wrong everything is traced and fitted again without guessing, the skeletons
#: reused, so the answer is the one the full skeleton gives either way (a test makes the
#: guess fail on purpose and compares). The horse in ``auto``: its ~8 ms skeleton had run
#: before the trace began; now it runs beside the trace, the detection and the fit.
SPECULATE_RADIUS = 2.0 * COARSE_RADIUS
FAMILY_OPTIONS: dict[str, dict[str, Any]] = {
    "rational": RATIONAL_OPTIONS,
    "epsilon-trig": {"max_iterations": TRIG_MAX_ITERATIONS},
}


@dataclass(frozen=True, slots=True)
class VectorizeOptions:
    """Options of :func:`vectorize` (the HTTP API documents each in ``api/openapi.yaml``)."""

    mode: str = "auto"
    threshold: int | None = None  # ink = gray < threshold (light ink: gray >= threshold); None: Otsu
    #: "dark" ink on a light ground, "light" ink on a dark one (the image is inverted first), or
    #: "auto": light when most of the border would be dark ink (BORDER_INK)
    ink: str = "dark"
    #: the ground's uneven brightness divided out before the threshold (binarize.flatten)
    flatten: bool = False
    speckle: int = 4  # px²: ink specks and holes smaller than this are removed
    smoothing: float = 0.33  # detection scale, × the stroke width (kept within 1.5–4 px)
    corner_sensitivity: float = 0.5  # 0: only turns over 100° are corners; 1: over 10° (0.5: 55°)
    detector: str = "classical"
    family: str = "kappa"
    tolerance: float = 1.0  # px: largest distance of the trace from the fitted curve
    #: … and at most this × the path's width (outlines: their component's, centrelines: the
    #: stroke's), so that thin ink keeps its shape; 0: ``tolerance`` alone
    width_tolerance: float = 0.2
    simplify: bool = False  # drop points while within tolerance (fewer segments, slower)
    max_paths: int = 2000  # most ink components, and most traced paths (outlines, holes, centrelines)
    #: seconds from the start of :func:`vectorize` after which ``simplify`` starts no more
    #: removals or polishes (the rest of the paths are returned as fitted, within tolerance,
    #: and ``simplify_stopped`` says so); None: no limit
    simplify_budget: float | None = None
    #: seconds from the start of :func:`vectorize` after which the fit inserts no more points
    #: (each path not refined by then is returned as fitted, ``within_tolerance`` saying
    #: whether the tolerance holds, and ``fit_stopped`` says so); None: no limit
    fit_budget: float | None = None
    #: pixel passes (a component's inscribed radius × its box's pixels) past which ``auto`` lets a
    #: reduced copy that finds an outline decide for the full skeleton (CLASSIFY_PIXEL_PASSES)
    thinning_budget: float = CLASSIFY_PIXEL_PASSES


class _Clock:
    def __init__(self) -> None:
        self.t = time.perf_counter()
        self.stages: dict[str, float] = {}

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.stages[name] = self.stages.get(name, 0.0) + (now - self.t) * 1e3
        self.t = now


def component_width(dist: np.ndarray, skel: np.ndarray) -> tuple[float, float]:
    """Median and 90th percentile stroke width (px) from the distance map on the skeleton."""
    vals = dist[skel]
    if len(vals) == 0:
        return 1.0, 1.0
    return float(2.0 * np.median(vals) - 0.5), float(2.0 * np.percentile(vals, 90) - 0.5)


def is_stroke(width: float, p90: float, box: tuple[int, int], margin: float = 1.0) -> bool:
    """``auto`` mode's rule: thin (≤ 8% of the box diagonal) and of even width (p90 ≤ 2.5 × median).

    ``margin`` widens both bounds by that factor (:data:`COARSE_MARGIN`).
    """
    diag = float(np.hypot(*box))
    return width <= margin * 0.08 * diag and p90 <= margin * 2.5 * max(width, 1.0)


def coarse_outline_width(
    sub: np.ndarray, radius: float, box: tuple[int, int], margin: float = COARSE_MARGIN,
    resolve: float = COARSE_MIN_WIDTH,
) -> float | None:  # fmt: skip
    """The width of a component that a reduced copy shows to be an outline (see COARSE_RADIUS), or None.

    ``sub`` is the component's mask in its box, ``radius`` its largest distance to the ground
    (its inscribed radius), ``margin`` by which the copy's statistics must fail the stroke
    rule (1: the rule itself), ``resolve`` the reduced pixels its median width must span.
    None: too thin to reduce, or the copy does not decide it; the full skeleton is then needed.
    """
    f = int(radius // COARSE_RADIUS)
    if f < 2:
        return None
    stats = _reduced_widths(sub, f)
    if stats is not None and stats[0] < resolve * f:
        # the median width not resolved: once more at a reduction that resolves it (with room:
        # the finer copy's median comes out a little narrower)
        f = min(f - 1, int(stats[0] // (COARSE_MARGIN * resolve)))
        stats = _reduced_widths(sub, f) if f >= 2 else None
    if stats is None:
        return None
    width, p90 = stats
    if width < resolve * f or width < COARSE_MARGIN * OUTLINE_WIDTH_CAP:
        return None
    return None if is_stroke(width, p90, box, margin) else width


def _reduced_widths(sub: np.ndarray, f: int) -> tuple[float, float] | None:
    """:func:`component_width` of ``sub`` reduced by ``f`` (in full-size pixels), or None: no skeleton."""
    h, w = sub.shape
    small = cv2.resize(sub.astype(np.uint8) * 255, (max(1, w // f), max(1, h // f)), interpolation=cv2.INTER_AREA)
    reduced = small >= 128
    vals = binarize.distance_map(reduced)[binarize.skeleton(reduced)]
    if len(vals) == 0:
        return None
    width, p90 = (2.0 * f * float(v) - 0.5 for v in (np.median(vals), np.percentile(vals, 90)))
    return width, p90


def detect(
    pts: FloatArray, closed: bool, width: float, opts: VectorizeOptions, reach: float = 3.0
) -> salient.Salient:
    """Salient points of a trace with the detector ``opts`` names (``reach``: corner window, px)."""
    scale_width = width * opts.smoothing * 3.0
    if opts.detector == "learned":
        from solver.raster import learned

        return learned.detect(pts, closed, outline.SPACING, scale_width, opts.corner_sensitivity, reach)
    return salient.classical(pts, closed, outline.SPACING, scale_width, opts.corner_sensitivity, reach)


#: ``width_tolerance`` takes no path's tolerance below this (px; the API's least ``tolerance``).
WIDTH_TOLERANCE_FLOOR = 0.1


def path_tolerance(opts: VectorizeOptions, width: float) -> float:
    """The fit tolerance of a path of ``width`` px: ``tolerance``, at most ``width_tolerance`` × the width.

    The width's bound stops at WIDTH_TOLERANCE_FLOOR (a ``tolerance`` below it stands).
    """
    if opts.width_tolerance > 0.0:
        return min(opts.tolerance, max(opts.width_tolerance * width, WIDTH_TOLERANCE_FLOOR))
    return opts.tolerance


def _path_json(fp: FittedPath, kind: str, pts: FloatArray, tolerance: float, extra: dict[str, Any]) -> dict[str, Any]:
    diags = [c.diagnostics for c in fp.curves]
    order = ("converged", "curvature-minimum", "max-iterations", "stalled", "non-finite", "unreachable")
    status = max((d.status for d in diags), key=lambda s: order.index(s) if s in order else len(order))
    points = [
        {"index": int(i), "position": [float(q[0]), float(q[1])], "kind": k, "score": float(s),
         "inserted": bool(ins), "curvature_peak": pk}
        for i, q, k, s, ins, pk in zip(fp.index, fp.position, fp.kind, fp.score, fp.inserted, fp.peak,
                                       strict=True)
    ]  # fmt: skip
    flat = sum(1 for p in points if p["curvature_peak"] is False)
    # continuity measured on the returned segments of every piece (between pieces: corners, G0)
    joins = [
        j for c in fp.curves for j in measure_joins(c.segment_set, c.closed, max(float(np.ptp(pts)), 1.0))
    ]
    # a path of several pieces joins them at corners; its straight pieces (corner to corner)
    # are lines by construction, and their collinearity note would only repeat that
    line_note = len(fp.curves) > 1
    notes = [*fp.notes, *(n for d in diags for n in d.notes
                          if not n.startswith("diagnostics not measured") and not (line_note and n == LINE_NOTE))]  # fmt: skip
    path, svg_error = fp.path_data()
    return {
        "kind": kind,
        "closed": fp.closed,
        **extra,
        "points": points,
        "segments": fp.segments,
        "path": path,
        "diagnostics": {
            "status": status,
            "converged": all(d.converged for d in diags),
            "iterations": fp.iterations,
            "rounds": fp.rounds,
            "max_error": fp.max_error,
            "mean_error": fp.mean_error,
            "tolerance": tolerance,
            "within_tolerance": fp.within_tolerance,
            "max_interpolation_error": max(d.max_interpolation_error for d in diags),
            "max_g1_angle": max((j.g1_angle for j in joins), default=0.0),
            "max_curvature_mismatch": max((j.mismatch for j in joins if not j.straight), default=0.0),
            "trace_samples": len(pts),
            "points_without_peak": flat,
            "svg_error": svg_error,
            "simplify_stopped": fp.simplify_stopped,
            "fit_stopped": fp.fit_stopped,
            "notes": notes[:20],
        },
    }


def _fit(pts: FloatArray, closed: bool, width: float, opts: VectorizeOptions,
         ends: tuple[str, str] = ("endpoint", "endpoint"), zone: float = 3.0,
         until: float = math.inf, fit_until: float = math.inf) -> FittedPath | None:  # fmt: skip
    """One trace's salient points and fitted path (None: too short, or its fit failed)."""
    return _finish(_start(pts, closed, width, opts, ends, zone, until, fit_until), opts)


def _start(pts: FloatArray, closed: bool, width: float, opts: VectorizeOptions,
           ends: tuple[str, str] = ("endpoint", "endpoint"), zone: float = 3.0,
           until: float = math.inf, fit_until: float = math.inf, fit_width: float | None = None,
           corner_width: float | None = None, ink: np.ndarray | None = None,
           rounding: float | None = None) -> StartedFit | None:  # fmt: skip
    """:func:`_fit` up to where the path's compiled loops run (``fit.start_polyline``).

    ``width`` sets the detection scale; ``fit_width`` (default ``width``) bounds the tolerance;
    ``corner_width`` (outlines: their component's width; None: no bound) the corners' shift
    and zone (CORNER_SHIFT_WIDTH, CORNER_ZONE_WIDTH); ``ink`` (centrelines: the ink mask) where
    a corner may move to (:func:`_on_ink`); ``rounding`` (outlines, :func:`corner_rounding`)
    how far a raster-sharp corner's trace passes its vertex (``fit.ROUNDED_CORNERS``; None: no
    such test).
    """
    if len(pts) < (4 if closed else 2):
        return None
    sal = detect(pts, closed, width, opts, zone)
    if not closed:
        # the ends are salient points of their own kind (a stem ending on a junction)
        keep = (sal.index > 0) & (sal.index < len(pts) - 1)
        idx = np.concatenate([[0], sal.index[keep], [len(pts) - 1]])
        kinds = [ends[0], *[k for k, m in zip(sal.kind, keep, strict=True) if m], ends[1]]
        score = np.concatenate([[1.0], sal.score[keep], [1.0]])
        sal = salient.Salient(index=idx.astype(np.int64), kind=kinds, score=score)
    shift = max(2.5, zone)
    if corner_width is not None:
        zone, shift = min(zone, CORNER_ZONE_WIDTH * corner_width), min(shift, CORNER_SHIFT_WIDTH * corner_width)
    try:
        return start_polyline(pts, closed, sal, spacing=outline.SPACING, family=opts.family,
                              family_options=FAMILY_OPTIONS.get(opts.family),
                              tolerance=path_tolerance(opts, width if fit_width is None else fit_width),
                              corner_zone=zone, max_corner_shift=shift,
                              corner_kept=None if ink is None else functools.partial(_on_ink, ink),
                              corner_rounding=rounding,
                              simplify=opts.simplify, simplify_until=until, fit_until=fit_until)  # fmt: skip
    except SolverError:
        return None


#: :func:`corner_rounding`: how far (× cos(φ/2), px) a raster-sharp corner's traced outline
#: passes its vertex, per px of the trace's smoothing σ and of its edge's blur (outline.edge_blur).
#: Fitted to the largest of 128 sharp corners (polygons, stars, block letters; 80 × 50 px rectangles
#: blurred by 0 / 0.5 / 1 / 1.5 px: 0.66 / 0.74 / 0.91 / 1.13 px at σ = 0.8, edge blur 0.52 /
#: 0.64 / 1.12 / 1.58): 0.54 σ + 0.44 blur. Two-level images add ROUND_TWO_LEVEL: the pixel
#: staircase moves a corner's trace by itself (squares turned 0°–89° in 1° steps: at most 1.30 at
#: σ = 1.5 and blur 0.43, near-diagonal sides at 41° and 49°, where 0.54 σ + 0.44 blur is 1.0).
ROUND_TRACE = 0.54
ROUND_EDGE = 0.44
ROUND_TWO_LEVEL = 0.15
#: an edge blur not measured counts as sharp anti-aliased ink's
ROUND_EDGE_DEFAULT = 0.5


def corner_rounding(smoothing: float, edge_blur: float, two_level: bool) -> float:
    """``fit.start_polyline``'s ``corner_rounding`` of an outline (px).

    ROUND_TRACE × its smoothing σ + ROUND_EDGE × its edge blur, + ROUND_TWO_LEVEL on a two-level image.
    """
    blur = edge_blur if math.isfinite(edge_blur) else ROUND_EDGE_DEFAULT
    return ROUND_TRACE * smoothing + ROUND_EDGE * blur + (ROUND_TWO_LEVEL if two_level else 0.0)


#: :func:`_on_ink`'s reach: a centreline corner may move to within this (px, either axis) of ink.
CORNER_INK_REACH = 0.5


def _on_ink(ink: np.ndarray, positions: FloatArray) -> np.ndarray:
    """Which of ``positions`` (k × 2, image px) lie within CORNER_INK_REACH of a pixel of the mask ``ink``.

    A centreline's corner moves from its skeleton sample to where the lines of its two sides
    meet: at a stroke's sharp turn that point is inside the stroke's ink or at its tip (the
    skeleton rounds the turn), but where the skeleton bends round a curve tight for the
    stroke (the bowl of a small e) the two lines met below the glyph, 1.5 px off its ink;
    there the corner stays where the skeleton has it (session 41).
    """
    h, w = ink.shape
    inside = np.zeros(len(positions), dtype=bool)
    for dx in (-CORNER_INK_REACH, 0.0, CORNER_INK_REACH):
        for dy in (-CORNER_INK_REACH, 0.0, CORNER_INK_REACH):
            cols = np.clip(np.floor(positions[:, 0] + dx).astype(np.int64), 0, w - 1)
            rows = np.clip(np.floor(positions[:, 1] + dy).astype(np.int64), 0, h - 1)
            inside |= ink[rows, cols]
    return inside


def _finish(started: StartedFit | None, opts: VectorizeOptions) -> FittedPath | None:
    """The rest of :func:`_fit`: the fitted path of a started fit (None: none, or it failed)."""
    if started is None:
        return None
    try:
        fp = started.finish()
    except SolverError:
        return None
    if opts.family == "rational":
        fp.notes.insert(0, f"rational weights: the clamped rule at tension {RATIONAL_TENSION:g} (the vectorize "
                           "default: at the rule's own tension 1 traced outlines solve slowly)")  # fmt: skip
    return fp


@dataclass(slots=True)
class Components:
    """The binarised image and its ink components: mode and stroke width of each."""

    level: int
    edge: float  # the gray of the ink edge (outlines; binarize.edge_level)
    binary: bool
    mask: np.ndarray
    labels: np.ndarray
    stats: np.ndarray
    mode: dict[int, str]
    width: dict[int, float]
    #: Skeleton pixels (rows, columns in its bounding box) of each component to be traced as
    #: a centreline: the trace reuses them instead of thinning the component again. Pixel
    #: lists, not masks: an image of many nested rings would hold a box-sized mask per ring.
    skeleton: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    #: Components ``auto`` classified on a reduced copy without its margin (CLASSIFY_PIXEL_PASSES):
    #: the note their paths carry.
    notes: dict[int, str] = field(default_factory=dict)
    #: Components taken to be outlines at the width cap while their full skeleton is computed
    #: on a thread (SPECULATE_RADIUS): the skeleton to come and the distance map in the box.
    pending: dict[int, tuple[Future[np.ndarray], np.ndarray]] = field(default_factory=dict)
    #: Full skeletons computed for ``pending`` components (masks in their boxes), to reuse.
    known: dict[int, np.ndarray] = field(default_factory=dict)
    #: False once :meth:`confirm` found a guess wrong: the traces are to be made again.
    held: bool = True
    #: The gray of the ink edge for centrelines (binarize.mean_edge_level; NaN: ``edge``).
    stroke_edge: float = math.nan
    #: Each component's widest inscribed circle's diameter − 0.5 px (at least 1; outline mode's
    #: ``width``), in every mode: what an outline's tolerance and trace smoothing are bounded by.
    inscribed: dict[int, float] = field(default_factory=dict)
    #: Bare ground − solid ink (binarize.edge_and_contrast): what an outline's edge blur is measured by.
    contrast: float = 0.0

    def confirm(self) -> bool:
        """Wait for the ``pending`` skeletons: whether each calls its component what it was taken for.

        Each is then classified as :func:`components` does without guessing; True when every
        one is an outline at least OUTLINE_WIDTH_CAP px wide (its width recorded as then), so
        the traces and fits made meanwhile stand. ``pending`` is empty after.
        """
        held = True
        for c, (job, dist) in self.pending.items():
            skel = job.result()
            self.known[c] = skel
            w_med, p90 = component_width(dist, skel)
            bw, bh = (int(v) for v in self.stats[c, 2:4])
            if is_stroke(w_med, p90, (bw, bh)) or w_med < OUTLINE_WIDTH_CAP:
                held = False
            else:
                self.width[c] = max(w_med, 1.0)
        self.pending = {}
        self.held = self.held and held
        return self.held


_CLASSIFY: ThreadPoolExecutor | None = None


def _classify_pool() -> ThreadPoolExecutor:
    """The thread that thins ``auto``'s thick components in full beside the trace (SPECULATE_RADIUS)."""
    global _CLASSIFY
    if _CLASSIFY is None:
        _CLASSIFY = ThreadPoolExecutor(1, thread_name_prefix="kcurve-classify")
    return _CLASSIFY


def _forget_pool() -> None:
    """In a forked child: the parent's thread does not exist there; a new one starts on use."""
    global _CLASSIFY
    _CLASSIFY = None


os.register_at_fork(after_in_child=_forget_pool)


def components(
    gray: np.ndarray, opts: VectorizeOptions, clock: _Clock | None = None, speculate: bool = False,
    known: dict[int, np.ndarray] | None = None,
) -> Components:  # fmt: skip
    """Binarise, remove speckles, label components; each gets its mode and stroke width.

    The width is 2 × the median distance to the ground along the component's skeleton
    (``auto``, ``centerline``); in ``outline`` mode, where it only sets the detection scale,
    the skeleton is skipped: 2 × the largest distance (capped at OUTLINE_WIDTH_CAP px by the
    trace anyway). ``auto`` classifies a thick component on a reduced copy first
    (:func:`coarse_outline_width`), and thins it in full only where that copy does not decide;
    with ``speculate`` a component of SPECULATE_RADIUS or more is thinned on a thread
    meanwhile, taken for an outline (``Components.pending``: the caller must
    :meth:`~Components.confirm` it). ``known``: full skeletons already computed, by component.
    """
    level = binarize.ink_threshold(gray, opts.threshold)
    mask, n_comp, labels, stats = binarize.ink_components(binarize.binarize(gray, level), opts.speckle)
    edge, contrast = binarize.edge_and_contrast(gray, level)
    binary = _distinct_values(gray) <= 2
    if n_comp - 1 > opts.max_paths:
        raise ValueError(f"the image has {n_comp - 1} ink components; the limit is {opts.max_paths}")
    dist = binarize.distance_map(mask)
    if clock:
        clock.lap("binarize")
    mode: dict[int, str] = {}
    width: dict[int, float] = {}
    inscribed: dict[int, float] = {}
    skeletons: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    notes: dict[int, str] = {}
    pending: dict[int, tuple[Future[np.ndarray], np.ndarray]] = {}
    for c in range(1, n_comp):
        x0, y0, bw, bh = (int(v) for v in stats[c, :4])
        sub = labels[y0 : y0 + bh, x0 : x0 + bw] == c
        radius = float(dist[y0 : y0 + bh, x0 : x0 + bw][sub].max())
        inscribed[c] = max(2.0 * radius - 0.5, 1.0)
        if opts.mode == "outline":
            width[c] = inscribed[c]
            mode[c] = "outline"
            continue
        coarse = None
        if opts.mode == "auto":
            coarse = coarse_outline_width(sub, radius, (bw, bh))
            passes = radius * bw * bh
            if coarse is None and passes > opts.thinning_budget:
                coarse = coarse_outline_width(sub, radius, (bw, bh), margin=1.0, resolve=BUDGET_MIN_WIDTH)
                if coarse is not None:
                    notes[c] = COARSE_NOTE.format(seconds=passes * THINNING_PASS_SECONDS)
        if coarse is not None:
            width[c] = coarse
            mode[c] = "outline"
            continue
        if speculate and opts.mode == "auto" and radius >= SPECULATE_RADIUS and not (known and c in known):
            pending[c] = (_classify_pool().submit(binarize.skeleton, sub), dist[y0 : y0 + bh, x0 : x0 + bw])
            width[c] = OUTLINE_WIDTH_CAP
            mode[c] = "outline"
            continue
        skel = known[c] if known and c in known else binarize.skeleton(sub)
        w_med, p90 = component_width(dist[y0 : y0 + bh, x0 : x0 + bw], skel)
        width[c] = max(w_med, 1.0)
        if opts.mode == "auto":
            mode[c] = "centerline" if is_stroke(w_med, p90, (bw, bh)) else "outline"
        else:
            mode[c] = opts.mode
        if mode[c] == "centerline":
            rows, cols = np.nonzero(skel)
            skeletons[c] = (rows, cols)
    if clock:
        clock.lap("classify")
    return Components(level, edge, binary, mask, labels, stats, mode, width, skeletons, notes, pending,
                      inscribed=inscribed, stroke_edge=binarize.mean_edge_level(gray, level),
                      contrast=contrast)  # fmt: skip


def _distinct_values(gray: np.ndarray) -> int:
    """How many gray levels ``gray`` uses (a histogram for uint8: no sort of every pixel)."""
    if gray.dtype == np.uint8:
        return int(np.count_nonzero(np.bincount(gray.ravel(), minlength=256)))
    return len(np.unique(gray))


def _component_at(labels: np.ndarray, p: FloatArray) -> int:
    h, w = labels.shape
    x, y = np.clip(np.round(p - 0.5).astype(int), 0, [w - 1, h - 1])
    return int(labels[y, x])


@dataclass(slots=True)
class Trace:
    """One traced path before fitting: its samples and what the detector and fit need."""

    points: FloatArray
    closed: bool
    kind: str  # "outline" | "centerline"
    width: float  # the width the detectors take (outlines: the component's, capped at 10 px)
    reach: float  # corner window, px
    component: int
    hole: bool = False
    stroke: centerline.Stroke | None = None
    #: the width the tolerance is bounded by (``width_tolerance``; outlines: the component's
    #: inscribed diameter, as in outline mode, whatever ``width`` the detectors take); None: ``width``
    fit_width: float | None = None
    #: outlines: how far (× cos(φ/2), px) a raster-sharp corner's trace passes its vertex
    #: (:func:`corner_rounding`: the trace's smoothing and its edge's blur); None: centrelines
    rounding: float | None = None

    @property
    def tolerance_width(self) -> float:
        """The width ``width_tolerance`` multiplies for this path (px)."""
        return self.width if self.fit_width is None else self.fit_width


def traces(
    gray: np.ndarray, opts: VectorizeOptions, clock: _Clock | None = None, speculate: bool = False,
    known: dict[int, np.ndarray] | None = None,
) -> tuple[Components, list[Trace]]:
    """Binarise, classify and trace every component (outlines, then centrelines).

    ``speculate``, ``known``: :func:`components`' (with ``speculate`` the caller confirms).
    """
    comps = components(gray, opts, clock, speculate, known)
    h, w = gray.shape
    out: list[Trace] = []
    outlined = [c for c, m in comps.mode.items() if m == "outline"]
    if outlined:
        out_mask = comps.mask if len(outlined) == len(comps.mode) else np.isin(comps.labels, outlined)
        base = TRACE_SMOOTHING_BINARY if comps.binary else TRACE_SMOOTHING

        def smoothing(chain: FloatArray) -> float:
            width = comps.inscribed.get(_component_at(comps.labels, chain[0]), OUTLINE_WIDTH_CAP)
            return min(base, TRACE_SMOOTHING_WIDTH * width)

        contours = outline.trace(out_mask, gray, comps.edge, smoothing, limit=opts.max_paths, contrast=comps.contrast)
        for ci, cont in enumerate(contours):
            comp = _component_at(comps.labels, cont.points[0]) or ci
            out.append(Trace(cont.points, True, "outline", min(comps.width.get(comp, OUTLINE_WIDTH_CAP), OUTLINE_WIDTH_CAP), 3.0, comp,
                             hole=cont.hole, fit_width=min(comps.inscribed.get(comp, OUTLINE_WIDTH_CAP), OUTLINE_WIDTH_CAP),
                             rounding=corner_rounding(cont.sigma, cont.blur, comps.binary)))  # fmt: skip
    for c, m in comps.mode.items():
        if m != "centerline":
            continue
        x0, y0, bw, bh = (int(v) for v in comps.stats[c, :4])
        xa, ya = max(x0 - 2, 0), max(y0 - 2, 0)
        xb, yb = min(x0 + bw + 2, w), min(y0 + bh + 2, h)
        sub = comps.labels[ya:yb, xa:xb] == c
        skel = None
        if c in comps.skeleton:
            # thinning sees the ground around the box either way (the component touches its
            # box; outside it is ground), so the box's skeleton, padded, is the margin's
            rows, cols = comps.skeleton[c]
            skel = np.zeros_like(sub)
            skel[rows + (y0 - ya), cols + (x0 - xa)] = True
        edge = comps.edge if math.isnan(comps.stroke_edge) else comps.stroke_edge
        strokes = centerline.trace(sub, gray[ya:yb, xa:xb], edge, comps.width[c], skeleton=skel)
        for s in strokes:
            s.points = s.points + np.array([xa, ya], dtype=np.float64)
            s.junctions = [(x + xa, y + ya) for x, y in s.junctions]
            out.append(Trace(s.points, s.closed, "centerline", s.width, max(3.0, 0.6 * s.width), c, stroke=s))
    if len(out) > opts.max_paths and not (comps.pending and not comps.confirm()):  # a wrong guess: no limit
        raise ValueError(f"the image traces to {len(out)} paths (outlines, holes, centrelines); "
                         f"the limit is {opts.max_paths}")  # fmt: skip
    if clock:
        clock.lap("trace")
    return comps, out


def ink_of(gray: np.ndarray, ink: str, threshold: int | None) -> tuple[str, int | None]:
    """``"dark"`` or ``"light"``: ``ink`` itself, or for ``"auto"`` what the image's border says.

    With it the threshold for dark ink as given, or (``auto`` taking dark ink) the level its
    border test computed, which the tracing then reuses instead of computing Otsu's again.
    """
    if ink != "auto":
        return ink, threshold
    border = np.concatenate([gray[0], gray[-1], gray[1:-1, 0], gray[1:-1, -1]])
    level = binarize.ink_threshold(gray, threshold)
    return ("light", threshold) if float(np.mean(border < level)) > BORDER_INK else ("dark", level)


_Fitted = tuple[list[dict[str, Any]], list[str], list[str], list[dict[str, Any]], list[dict[str, Any]]]


def _fitted(found: list[Trace], comps: Components, opts: VectorizeOptions, colour: str, until: float,
            fit_until: float) -> _Fitted | None:  # fmt: skip
    """Every trace fitted, in order: paths, SVG fills and strokes, junctions, failed traces.

    None where ``comps`` guessed a component wrong (:meth:`Components.confirm`, checked before
    the first path is finished): the caller traces the image again.
    """
    paths: list[dict[str, Any]] = []
    svg_fill: list[str] = []
    svg_strokes: list[str] = []
    junctions: list[dict[str, Any]] = []
    failed: list[dict[str, Any]] = []
    # a guess already found wrong (by the path limit's check), or guesses that no trace follows
    if not comps.held or (comps.pending and not found and not comps.confirm()):
        return None
    # each path is started (detection, pieces, their compiled loops set going on the fit's
    # threads) before the one before it is finished, so that its preparation overlaps them
    ahead = 1 if fit.FIT_THREADS > 1 else 0
    started: list[StartedFit | None] = []
    for k, tr in enumerate(found):
        while len(started) <= min(k + ahead, len(found) - 1):
            nxt = found[len(started)]
            ends = nxt.stroke.ends if nxt.stroke is not None else ("endpoint", "endpoint")
            started.append(_start(nxt.points, nxt.closed, nxt.width, opts, ends, zone=nxt.reach, until=until,
                                  fit_until=fit_until, fit_width=nxt.tolerance_width,
                                  corner_width=nxt.tolerance_width if nxt.kind == "outline" else None,
                                  ink=comps.mask if nxt.kind == "centerline" else None,
                                  rounding=nxt.rounding))  # fmt: skip
        if k == 0 and comps.pending and not comps.confirm():
            for dropped in started:  # the fits under way are let finish (on their threads), then dropped
                _finish(dropped, opts)
            return None
        fp = _finish(started[k], opts)
        started[k] = None
        if fp is None:
            failed.append({"kind": tr.kind, "samples": len(tr.points), "component": tr.component})
            continue
        if tr.kind == "outline":
            if tr.component in comps.notes:
                fp.notes.insert(0, comps.notes[tr.component])
            paths.append(_path_json(fp, "outline", tr.points, path_tolerance(opts, tr.tolerance_width),
                                    {"hole": tr.hole, "component": tr.component}))  # fmt: skip
            svg_fill.append(paths[-1]["path"])
            continue
        assert tr.stroke is not None
        paths.append(_path_json(fp, "centerline", tr.points, path_tolerance(opts, tr.tolerance_width),
                                {"width": tr.stroke.width, "component": tr.component}))  # fmt: skip
        svg_strokes.append(f'<path d="{paths[-1]["path"]}" fill="none" stroke="{colour}" '
                           f'stroke-width="{number(tr.stroke.width)}" stroke-linecap="round" '
                           'stroke-linejoin="round"/>')  # fmt: skip
        junctions.extend({"position": [q[0], q[1]], "component": tr.component} for q in tr.stroke.junctions)
    return paths, svg_fill, svg_strokes, junctions, failed


def vectorize(gray: np.ndarray, options: VectorizeOptions | None = None) -> dict[str, Any]:
    """Trace, detect and fit every path of ``gray`` (uint8, H × W); see the module docstring.

    Light ink (``ink``) is traced as dark ink of the inverted image (255 − gray), with the
    threshold T (light ink: gray ≥ T) as 256 − T there; the SVG then draws it white on black.
    """
    opts = options or VectorizeOptions()
    clock = _Clock()
    until = math.inf if opts.simplify_budget is None else clock.t + opts.simplify_budget
    fit_until = math.inf if opts.fit_budget is None else clock.t + opts.fit_budget
    h, w = gray.shape
    ink, level = ink_of(gray, opts.ink, opts.threshold)
    if ink == "dark" and level != opts.threshold and not opts.flatten:  # auto's Otsu level, not computed again
        opts = dataclasses.replace(opts, threshold=level)
    elif ink == "light":
        gray = 255 - gray
        opts = dataclasses.replace(opts, threshold=None if opts.threshold is None else 256 - opts.threshold)
    if opts.flatten:  # (the threshold, given or Otsu's, is the flattened image's)
        gray = binarize.flatten(gray)
    # auto on several cores guesses that thick components are outlines while they are thinned
    # (SPECULATE_RADIUS); a wrong guess, found before any path is finished, is traced again
    known: dict[int, np.ndarray] | None = None
    colour = "#fff" if ink == "light" else "#000"
    for speculate in ((True, False) if fit.FIT_THREADS > 1 else (False,)):
        comps, found = traces(gray, opts, clock, speculate=speculate, known=known)
        done = _fitted(found, comps, opts, colour, until, fit_until)
        if done is not None:
            break
        known = comps.known
    assert done is not None, "without guessing every trace is fitted"
    paths, svg_fill, svg_strokes, junctions, failed = done
    clock.lap("fit")
    # as the image shows it: light ink is drawn white on a black ground
    body = [f'<rect width="{w}" height="{h}" fill="#000"/>'] if ink == "light" else []
    if svg_fill:
        body.append(f'<path d="{" ".join(svg_fill)}" fill="{colour}" fill-rule="evenodd"/>')
    body.extend(svg_strokes)
    document = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">'
                + "".join(body) + "</svg>")  # fmt: skip
    clock.lap("export")
    return {
        "image": {"width": w, "height": h, "ink": ink, "threshold": comps.level if ink == "dark" else 256 - comps.level,
                  "binary": comps.binary},  # fmt: skip
        "paths": paths,
        "junctions": junctions,
        "failed": failed,
        "svg": document,
        "segments": sum(len(p["segments"]) for p in paths),
        "simplify_stopped": any(p["diagnostics"]["simplify_stopped"] for p in paths),
        "fit_stopped": any(p["diagnostics"]["fit_stopped"] for p in paths),
        "timings": {k: round(v, 3) for k, v in clock.stages.items()},
    }
