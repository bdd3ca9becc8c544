"""Salient points of a traced polyline: corners and curvature maxima.

Two detectors share :func:`features` (curvature and integrated turn at several scales, all
in pixels relative to the stroke width) and :func:`suppress` (non-maximum suppression):

- ``classical``: Gaussian-smoothed curvature at the detection scale; a point whose turn
  over a short window passes ``corner_angle`` and is concentrated there (the turn over
  twice the window adds little) is a corner (a square end narrower than the window, one
  corner to that test, is split into its two: :func:`split_ends`); other local maxima of
  |κ| are curvature maxima.
- ``learned``: a small MLP (``solver/raster/models/salient.onnx``, trained by
  ``scripts/train_salient.py`` on synthetic sketches it generates) scores every sample as
  none / corner / curvature maximum from the same features; run with onnxruntime.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from solver.points import FloatArray, IntArray
from solver.raster import polyline

CORNER = "corner"
CURVATURE_MAX = "curvature-max"
ENDPOINT = "endpoint"
JUNCTION = "junction"

#: A curvature maximum must reach |κ| ≥ 1 / (PEAK_FLOOR × scale) and stand out of its
#: surroundings by PEAK_PROMINENCE of its height (scipy's prominence).
PEAK_FLOOR = 10.0
PEAK_PROMINENCE = 0.6
#: ... and still be a maximum of at least PERSIST × that floor at twice the scale.
PERSIST = 1.0
#: The corner angle falls from 100° at sensitivity 0 by CORNER_SLOPE degrees per unit of sensitivity.
CORNER_SLOPE = 90.0

#: Square ends (:func:`split_ends`): a corner turning by more than SPLIT_TURN × the corner
#: angle is looked at again with chords SPLIT_PX px long; it becomes two corners where that
#: finer turn has two peaks past the angle, SPLIT_GAP px apart at least, that hold at least
#: SPLIT_SHARE of its turn between them, with the turn between them falling under SPLIT_VALLEY
#: of the smaller peak.
SPLIT_TURN = 2.0
SPLIT_PX = 1.0
SPLIT_GAP = 2.0
SPLIT_SHARE = 0.8
SPLIT_VALLEY = 0.65  # a 5 px bar's end turned by 71°: 0.50; a round cap's flat top: ~0.95
#: A step (a notch, a serif's shoulder: two opposite turns a few px apart) is two corners:
#: the corner suppression, which keeps the largest turn within its radius (3 windows), also
#: takes the step's other corner, where each of the two is a single corner (its turn under
#: SPLIT_TURN × the angle: no square end or spike) whose turn across SPLIT_PX chords peaks
#: past the angle (:func:`steps`). False: the suppression alone (the detector until session 43).
STEPS = True
#: Whether a step's two corners (STEPS; ``learned.PLATEAU_TURNS``) sit where the turn across
#: 1 px chords peaks (``single_corner``) rather than where the corner test's turn does: across a
#: 4 px step that turn, its chords 1–2 windows (3.5–7 px) away, peaks ~3.5 px up each riser.
STEP_PLACE = True
SPLIT = True  # False: no split (the detector until session 30)
#: ... and where those 1 px chords see one broad peak (the square end of a stroke 3.5–4.5 px
#: thick: its two corners, rounded over ~1 px by the trace, lie closer than the chords reach),
#: once more with chords SPLIT_FINE_PX long: two peaks of that turn past SPLIT_FINE_PEAK,
#: SPLIT_GAP px apart or more, the turn between them under SPLIT_FINE_VALLEY of the smaller
#: one, and the trace's heading turning by the corner angle or more from the window's start
#: to the valley and from the valley to its end (a square end: ~90° each). Measured on bars
#: and round-capped lines (cv2.line) 3–8 px thick turned by 0–84° in steps of 7°, (valley
#: ratio, smaller peak): square ends 4 px (0.28–0.61, 45–55°) but one (0.72, 42°), 4.5 px
#: (0.29–0.48, 44–50°), 3.5 px 0.31–0.82; round caps 4–7 px ≥ 0.73 where their peaks pass
#: 37° (a 4.5 px cap: 0.75 at 43°), deeper valleys only between peaks under 31°. Round caps
#: 3–7 px: none split; square ends: 4.5 px all, 4 px 25 of 26, 3.5 px 17 of 24, 3 px 7 of 24
#: (their ends are as round as caps to the trace).
SPLIT_FINE_PX = 0.5
#: A pair of corners already within two windows of each other, both past SPLIT_TURN × the
#: angle the same way and with no third one near (the learned detector's pairs: its
#: probability peaks can sit ~1 px along a side of a 4–6 px end), is placed again where the
#: same tests find the end's two corners, around the pair's middle (PAIR_PLACE); where they
#: find none (a round cap, which the model can take for a square end), the pair becomes one
#: corner at its middle, as the classical detector has it (PAIR_MERGE). Round-capped strokes
#: (cv2.polylines) 3–8 px turned 0–84° in steps of 7°: caps with two learned corners 6 → 3 of
#: 182, one corner of such a pair had sat ~1.6 px outside the ink; the samples' outputs and
#: the held-out F1 are unchanged.
PAIR_PLACE = True
PAIR_MERGE = True
#: ... and so is a run of up to PAIR_RUN corners each within two windows of the next, all
#: turning the same way, one of them past SPLIT_TURN × the angle (a cap's tip and the shoulder
#: beside it or both, where the model sees corners; session 41, with the model retrained on
#: the ink-side traces: two or three corners on 6 of the 182 round caps before, none after).
#: Until session 41 only a pair both past SPLIT_TURN × the angle was, and a pair one of whose
#: corners had a run of its own was left as it was.
PAIR_RUN = 3
SPLIT_FINE_PEAK = np.radians(40.0)
SPLIT_FINE_VALLEY = 0.70

#: A square end 2–4 corner windows wide (an 8 px bar's, the window 3 px): the corner test's
#: wider turn (chords 2–4 windows away) spans both of its right angles, ~180°, so neither passes
#: the concentration test (|wider turn| ≤ 1.35 × its turn), and with its corners' own turns
#: ~90° it is no end to :func:`split_ends` either. Turned 0–84° in steps of 7°, 8 px bars kept
#: their four corners at 1 of 13 angles (at 17°: none, 9 segments). Where the wider turn passes
#: SPLIT_TURN × the angle, its peak is looked at as an end (:func:`wide_ends`): two peaks of the
#: 1 px-chord turn past the angle within ±WIDE_REACH windows, 2 windows apart or more and at
#: most WIDE_WIDTH × the stroke width (a glyph's 2.3 px strokes turn that much between two
#: corners 8–17 px apart, no end of theirs), holding SPLIT_SHARE of the wider turn, with a
#: valley under SPLIT_VALLEY of the smaller one and the heading turning by the angle twice;
#: each without a corner within a window becomes one. False: the detector until session 45.
#: Whether a spike's tip (a corner past SPLIT_TURN × the angle that stays one corner) is placed
#: where the turn across SPLIT_PX chords peaks within a window of it (``spike_tips``). The corner
#: test's turn (chords 1–2 windows away) peaks at a symmetric spike's tip, but where the tip's two
#: sides curve unlike each other (a crescent's cusp between its outer and inner arcs) it peaks
#: inside the ink: a crescent's cusps came out 2.5–3 px short of the tips, with a curvature
#: maximum inserted at each tip beside them. Only on ink SPIKE_MIN_WIDTH px wide or more: on a
#: page of 2.3 px glyph strokes, whose ends are such corners, IoU fell 0.830 → 0.812. False:
#: until session 46.
SPIKE_PLACE = True
SPIKE_MIN_WIDTH = 5.0
WIDE_ENDS = True
WIDE_REACH = 4
WIDE_WIDTH = 1.5

#: A corner's turn must be concentrated: across chords 2–4 windows away the trace turns by at
#: most CONCENTRATION × its turn across 1–2 windows (an arc's turn would double).
CONCENTRATION = 1.35

#: Detection scales, multiples of the base scale (px), at which features are computed.
FEATURE_SCALES = (0.5, 1.0, 2.0, 4.0, 8.0)


@dataclass(slots=True)
class Salient:
    """Detected points on one polyline: sample indices, kinds and scores in [0, 1]."""

    index: IntArray
    kind: list[str]
    score: FloatArray


def base_scale(width: float) -> float:
    """The detection scale unit, px: a third of the stroke width, kept within [1.5, 4]."""
    return float(np.clip(width / 3.0, 1.5, 4.0))


def features(pts: FloatArray, closed: bool, spacing: float, scale: float) -> FloatArray:
    """Per-sample features, shape (n, 3 * len(FEATURE_SCALES)), dimensionless.

    For each scale σ = f * scale: curvature × σ at Gaussian scale σ, and the integrated
    turn over ±σ and over ±2σ (radians). Dimensionless so that one model serves every size.
    """
    cols = []
    for f in FEATURE_SCALES:
        sigma = f * scale
        k = polyline.curvature(pts, closed, sigma / spacing)
        w = max(1, int(round(sigma / spacing)))
        cols.append(k * sigma)
        cols.append(polyline.turning(pts, closed, w, 2 * w))
        cols.append(polyline.turning(pts, closed, 2 * w, 4 * w))
    return np.column_stack(cols).astype(np.float64)


def suppress(score: FloatArray, closed: bool, radius: int, floor: float) -> IntArray:
    """Indices of samples that are the largest score within ±``radius`` and above ``floor``."""
    n = len(score)
    if n == 0:
        return np.zeros(0, np.int64)
    from scipy.ndimage import maximum_filter1d

    mode = "wrap" if closed else "nearest"
    size = 2 * radius + 1
    if closed and size > n:
        size = n if n % 2 else n - 1
    peak = maximum_filter1d(score, size=max(size, 1), mode=mode)
    cand = np.flatnonzero((score >= peak) & (score > floor))
    # plateaus: keep the first sample of each run of equal maxima
    keep: list[int] = []
    for i in cand:
        if keep and (i - keep[-1]) <= radius and score[keep[-1]] >= score[i]:
            continue
        keep.append(int(i))
    if closed and len(keep) > 1 and (keep[0] + n - keep[-1]) <= radius:
        if score[keep[-1]] > score[keep[0]]:
            keep.pop(0)
        else:
            keep.pop()
    return np.asarray(keep, np.int64)


def peaks(values: FloatArray, closed: bool, distance: int, height: float, rel_prominence: float) -> IntArray:
    """Local maxima of ``values`` with a height floor, sorted: ``scipy.signal.find_peaks``'s.

    Each peak needs a prominence of at least ``rel_prominence`` times its height; closed
    input wraps around (padded by ``3 * distance + 2`` samples each way, as for scipy). The
    same indices as ``find_peaks(ext, height=height, distance=distance, prominence=0.0)``
    (a test holds them to it) in two compiled passes, without its ~50–100 µs of Python per
    call (two calls per traced path: ~6% of a page of glyph outlines).
    """
    n = len(values)
    if n < 3:
        return np.zeros(0, np.int64)
    pad = min(n, 3 * distance + 2) if closed else 0
    ext = np.concatenate([values[n - pad :], values, values[:pad]]) if closed else values
    ext = np.ascontiguousarray(ext, dtype=np.float64)
    found = _maxima_at_least(ext, float(height))
    # the distance rule keeps the highest first: scipy orders them by np.argsort, ties included
    order = np.argsort(ext[found])
    out: IntArray = _peaks_kept(ext, found, order, float(max(1, distance)), float(rel_prominence), pad, n)
    return out


@njit(cache=True, nogil=True)
def _maxima_at_least(x: FloatArray, height: float) -> IntArray:
    """The local maxima of ``x`` at least ``height``: scipy's ``_local_maxima_1d`` (a plateau's middle, rounded down)."""
    n = len(x)
    out = np.empty(n // 2 + 1, dtype=np.int64)
    m = 0
    i = 1
    last = n - 1
    while i < last:
        if x[i - 1] < x[i]:
            ahead = i + 1
            while ahead < last and x[ahead] == x[i]:
                ahead += 1
            if x[ahead] < x[i]:
                mid = (i + ahead - 1) // 2
                if x[mid] >= height:
                    out[m] = mid
                    m += 1
                i = ahead
        i += 1
    return out[:m]


@njit(cache=True, nogil=True)
def _peaks_kept(
    x: FloatArray, found: IntArray, order: IntArray, distance: float, rel_prominence: float, pad: int, n: int
) -> IntArray:
    """The peaks of ``found`` kept, less ``pad``, within [0, n): scipy's rules in its order.

    Its distance rule (``_select_by_peak_distance``: highest first, by ``order``), then a
    prominence (``_peak_prominences`` over the whole signal) of at least ``rel_prominence`` ×
    the height where that is positive.
    """
    k = len(found)
    keep = np.ones(k, dtype=np.bool_)
    reach = math.ceil(distance)
    for r in range(k - 1, -1, -1):
        j = order[r]
        if not keep[j]:
            continue
        q = j - 1
        while q >= 0 and found[j] - found[q] < reach:
            keep[q] = False
            q -= 1
        q = j + 1
        while q < k and found[q] - found[j] < reach:
            keep[q] = False
            q += 1
    out = np.empty(k, dtype=np.int64)
    m = 0
    size = len(x)
    for j in range(k):
        if not keep[j]:
            continue
        peak = found[j]
        top = x[peak]
        if rel_prominence > 0.0:
            left = top
            i = peak
            while i >= 0 and x[i] <= top:
                if x[i] < left:
                    left = x[i]
                i -= 1
            right = top
            i = peak
            while i < size and x[i] <= top:
                if x[i] < right:
                    right = x[i]
                i += 1
            if not top - max(left, right) >= rel_prominence * top:
                continue
        at = peak - pad
        if 0 <= at < n:
            out[m] = at
            m += 1
    return out[:m]


def corner_angle(sensitivity: float) -> float:
    """The turn (radians) a corner must pass at ``corner_sensitivity``: 100° at 0 to 10° at 1."""
    return float(np.radians(100.0 - CORNER_SLOPE * sensitivity))


def corner_window(spacing: float, scale: float, corner_reach: float | None) -> int:
    """The corner test's window, samples: the detection scale, or ``corner_reach`` where wider."""
    return max(1, int(round(max(scale, corner_reach or 0.0) / spacing)))


def corner_turn(
    pts: FloatArray, closed: bool, spacing: float, scale: float, corner_reach: float | None
) -> FloatArray:  # fmt: skip
    """The turn across each sample between the chords ±(1..2) corner windows away (radians, signed)."""
    w = corner_window(spacing, scale, corner_reach)
    return polyline.turning(pts, closed, w, 2 * w)


class FineTurn:
    """The turn across SPLIT_PX chords of one trace, computed at its first use.

    The corner tests that look at a corner's finer turn (``single_corner``, ``split_ends``,
    ``spike_tips``, ``wide_ends``) share one per trace (:func:`classical`): each had computed it
    again, up to four times a path. ``width``: its chords' length in samples.
    """

    __slots__ = ("_closed", "_pts", "_turn", "width")

    def __init__(self, pts: FloatArray, closed: bool, spacing: float) -> None:
        self._pts, self._closed = pts, closed
        self.width = max(1, int(round(SPLIT_PX / spacing)))
        self._turn: FloatArray | None = None

    def __call__(self) -> FloatArray:
        """The turn (radians, signed) at each sample."""
        if self._turn is None:
            self._turn = polyline.turning(self._pts, self._closed, self.width, 2 * self.width)
        return self._turn


def steps(
    pts: FloatArray, closed: bool, spacing: float, corners: IntArray, score: FloatArray, turn: FloatArray,
    angle: float, window: int, radius: int, fine: FineTurn | None = None,
) -> tuple[IntArray, dict[int, int]]:  # fmt: skip
    """``corners`` (the suppression's) with the second corners of steps added (see STEPS), and which moved.

    ``score`` is the corner test's score and ``turn`` its signed turn per sample (chords
    ``window`` samples away), ``radius`` the suppression's. The turns of either sign are
    suppressed apart; a corner of one sign that only the other sign's larger turn had
    suppressed is added where a corner of the other sign lies within twice ``radius`` of it
    (the turn the suppression saw is the other corner's, spread over a window either side of
    it) and both are sharp single corners (STEPS). A blocky glyph's 7 px steps had kept one
    corner each, the other rounded into the fitted curve. A step's corners are placed at
    their finer turn's peak (STEP_PLACE); the second value maps each moved corner to the
    sample it was found at.
    """
    n = len(pts)
    both = np.union1d(suppress(np.where(turn > 0, score, 0.0), closed, radius, 0.0),
                      suppress(np.where(turn < 0, score, 0.0), closed, radius, 0.0))  # fmt: skip
    extra = np.setdiff1d(both, corners)
    if not len(extra):
        return corners, {}
    peak = single_corner(pts, closed, spacing, turn, angle, window, fine)

    add: list[int] = []
    paired: set[int] = set()
    for e in (int(v) for v in extra):
        if peak(e) is None:
            continue
        partners = [int(c) for c in both if turn[c] * turn[e] < 0 and _apart(int(c), e, n, closed) <= 2 * radius
                    and peak(int(c)) is not None]  # fmt: skip
        if partners:
            add.append(e)
            paired.update([e, *partners])
    if not add:
        return corners, {}
    out = np.union1d(corners, np.asarray(add, dtype=np.int64))
    if not STEP_PLACE:
        return out, {}
    moved: dict[int, int] = {}
    placed: list[int] = []
    for i in (int(v) for v in out):
        at = peak(i) if i in paired else None  # (every paired corner has its peak: checked above)
        if at is not None and at != i:
            moved.setdefault(at, i)
        placed.append(i if at is None else at)
    return np.unique(placed).astype(np.int64), moved


def single_corner(
    pts: FloatArray, closed: bool, spacing: float, turn: FloatArray, angle: float, window: int,
    fine: FineTurn | None = None,
) -> Callable[[int], int | None]:  # fmt: skip
    """Where a sample's sharp single corner is, or None: a step's (STEPS), a learned plateau's (``learned.PLATEAU_TURNS``).

    A sample is one where its turn (``turn``: the corner test's, chords ``window`` samples
    away) is under SPLIT_TURN × ``angle`` (not a square end or a spike's tip, which turn by
    more), and the turn across chords SPLIT_PX long peaks past ``angle`` within ``window`` of
    it, with the same sign; that peak is where the corner is (STEP_PLACE). The finer turn is
    computed at the first question.
    """
    n = len(pts)
    offs = np.arange(-window, window + 1)
    finer = fine or FineTurn(pts, closed, spacing)

    def where(i: int) -> int | None:
        if abs(turn[i]) >= SPLIT_TURN * angle:
            return None
        at = (i + offs) % n if closed else np.clip(i + offs, 0, n - 1)
        seen = np.sign(turn[i]) * finer()[at]
        k = int(np.argmax(seen))
        return int(at[k]) if seen[k] >= angle else None

    return where


def split_ends(
    pts: FloatArray, closed: bool, spacing: float, corners: IntArray, turn: FloatArray, angle: float, window: int,
    fine_turn: FineTurn | None = None,
) -> tuple[IntArray, FloatArray]:  # fmt: skip
    """Corners with a square end's two right angles merged into one, split again.

    ``corners`` are sorted along the trace; ``turn`` is the corner test's signed turn per
    sample (chords ``window`` samples away), by which a square end narrower than the window
    (a thin stroke's, a serif's) reads as one corner turning ~180° at its middle. Such a corner (past SPLIT_TURN × ``angle``) is looked at
    with chords SPLIT_PX px long: where that turn has two peaks of the corner's sign past
    ``angle``, SPLIT_GAP px apart or more, holding SPLIT_SHARE of the corner's turn between them
    and with a straight stretch between (the turn there under SPLIT_VALLEY of the smaller
    peak), the two peaks are the corners; where those chords see one broad peak (ends 3.5–4.5
    px wide), chords SPLIT_FINE_PX long may still find the two (see SPLIT_FINE_PX). A spike's
    tip (one peak) and a round cap (its turn spread evenly, no peak standing out) stay one
    corner. A close pair of corners (the learned detector's) is placed again, or merged, by
    the same tests (PAIR_PLACE). Returns the corners and their finer turns (the corner's own
    turn where it stays one).
    """
    n = len(pts)
    corners = np.asarray(corners, dtype=np.int64)
    own = turn[corners]
    big = np.flatnonzero(np.abs(own) >= SPLIT_TURN * angle)
    if not len(big):
        return corners, own
    fine_turn = fine_turn or FineTurn(pts, closed, spacing)
    fine, wf = fine_turn(), fine_turn.width
    gap = max(1, int(round(SPLIT_GAP / spacing)))
    offs = np.arange(-2 * window, 2 * window + 1)
    finer: list[FloatArray] = []  # the SPLIT_FINE_PX turn, once some corner needs it

    def end_at(c: int, sign: float, whole: float) -> tuple[int, int, float, float] | None:
        # the two corners of a square end around sample c (turning ``whole``), or None
        at = (c + offs) % n if closed else np.clip(c + offs, 0, n - 1)
        f = sign * fine[at]
        pair = _end_peaks(f, angle, gap, whole)
        if pair is None and SPLIT_FINE_PX > 0.0:
            if not finer:
                wff = max(1, int(round(SPLIT_FINE_PX / spacing)))
                finer.append(polyline.turning(pts, closed, wff, 2 * wff))
            f = sign * finer[0][at]
            pair = _two_peaks(f, SPLIT_FINE_PEAK, gap, SPLIT_FINE_VALLEY)
            if pair is not None:
                valley = pair[0] + int(np.argmin(f[pair[0] : pair[1] + 1]))
                if not _square_turns(pts, closed, at, valley, sign, angle, wf):
                    pair = None
        if pair is None:
            return None
        lo, hi = pair
        return int(at[lo]), int(at[hi]), float(sign * f[lo]), float(sign * f[hi])

    m = len(corners)
    bigs = {int(q) for q in big}

    def close(q: int, step: int) -> bool:  # the neighbour of corner q that way is within 2 windows
        if m < 2 or (not closed and not 0 <= q + step < m):
            return False
        return (step * (int(corners[(q + step) % m]) - int(corners[q]))) % n <= 2 * window

    split: dict[int, tuple[int, int, float, float]] = {}  # position in corners → the two corners, turns
    pairs: dict[int, tuple[int, int, float, float]] = {}  # a close pair's first → its two corners again
    merged: dict[int, int] = {}  # a close pair's first → the one corner it becomes (no square end there)
    runs: dict[int, list[int]] = {}  # a close pair's (or three's) first → its members
    seen: set[int] = set()
    for q in sorted(bigs):
        if q in seen:
            continue
        c = int(corners[q])
        sign = 1.0 if own[q] > 0 else -1.0
        # (corners come sorted along the trace: the nearest others are its neighbours) the run
        # of corners around q each within two windows of the next, up to PAIR_RUN of them
        run = [q]
        while len(run) <= PAIR_RUN and close(run[0], -1) and (run[0] - 1) % m not in run:
            run.insert(0, (run[0] - 1) % m)
        while len(run) <= PAIR_RUN and close(run[-1], 1) and (run[-1] + 1) % m not in run:
            run.append((run[-1] + 1) % m)
        seen.update(run)
        if len(run) > 1:
            # the learned detector's close corners, alone: placed again at their end's two
            # peaks (PAIR_PLACE), or one corner at their middle (PAIR_MERGE)
            if PAIR_PLACE and len(run) <= PAIR_RUN and all(own[r] * own[q] > 0 for r in run):
                first, last = int(corners[run[0]]), int(corners[run[-1]])
                mid = first + ((last - first) % n) // 2
                mid = mid % n if closed else mid
                found = end_at(mid, sign, max(abs(own[r]) for r in run))
                if found is not None:
                    pairs[run[0]] = found
                elif PAIR_MERGE:
                    merged[run[0]] = mid
                runs[run[0]] = run
            continue
        found = end_at(c, sign, abs(own[q]))
        if found is not None:
            split[q] = found
    if not split and not pairs and not merged:
        return corners, own
    out: list[int] = []
    turns: list[float] = []
    skip = {r for q in (*pairs, *merged) for r in runs[q][1:]}
    for q, c in enumerate(corners):
        if q in skip:
            continue
        if q in merged:
            out.append(merged[q])
            turns.append(float(turn[merged[q]]))
            continue
        if q in split or q in pairs:
            a, b, ta, tb = split[q] if q in split else pairs[q]
            out += [a, b]
            turns += [ta, tb]
        else:
            out.append(int(c))
            turns.append(float(own[q]))
    idx = np.asarray(out, dtype=np.int64)
    order = np.argsort(idx, kind="stable")
    idx, tv = idx[order], np.asarray(turns, dtype=np.float64)[order]
    keep = np.ones(len(idx), dtype=bool)
    keep[1:] = idx[1:] != idx[:-1]
    return idx[keep], tv[keep]


def spike_tips(
    pts: FloatArray, closed: bool, spacing: float, corners: IntArray, turns: FloatArray, angle: float, window: int,
    fine_turn: FineTurn | None = None,
) -> IntArray:  # fmt: skip
    """``corners`` with each spike's tip moved to where its finer turn peaks (SPIKE_PLACE).

    A spike is a corner whose ``turns`` (``split_ends``' answer) pass SPLIT_TURN × ``angle``; it
    moves to the sample within ``window`` where the turn across SPLIT_PX chords of its sign
    peaks, if that peak is a spike's too (past SPLIT_TURN × ``angle``: a round cap's evenly
    spread turn is not, and its corner stays).
    """
    big = np.flatnonzero(np.abs(turns) >= SPLIT_TURN * angle)
    if not len(big):
        return corners
    n = len(pts)
    fine = (fine_turn or FineTurn(pts, closed, spacing))()
    offs = np.arange(-window, window + 1)
    out = np.asarray(corners, dtype=np.int64).copy()
    for q in big:
        c = int(out[q])
        at = (c + offs) % n if closed else np.clip(c + offs, 0, n - 1)
        seen = np.sign(turns[q]) * fine[at]
        k = int(np.argmax(seen))
        if seen[k] >= SPLIT_TURN * angle:
            out[q] = int(at[k])
    return out


def wide_ends(
    pts: FloatArray, closed: bool, spacing: float, corners: IntArray, turns: FloatArray, wide: FloatArray,
    angle: float, window: int, width: float, fine_turn: FineTurn | None = None,
) -> tuple[IntArray, FloatArray]:  # fmt: skip
    """Corners with those of square ends 2–4 windows wide added (see WIDE_ENDS).

    ``corners`` and their ``turns`` as :func:`split_ends` gives them; ``wide`` is the turn across
    chords 2–4 windows (``window`` samples) away, signed; ``width`` the detection width (px: the
    stroke width at the default smoothing). Returns the corners, sorted, and their turns (an
    added corner's: its 1 px-chord turn).
    """
    n = len(pts)
    ends = suppress(np.where(np.abs(wide) >= SPLIT_TURN * angle, np.abs(wide), 0.0), closed, 2 * window, 0.0)
    if not len(ends):
        return corners, turns
    fine_turn = fine_turn or FineTurn(pts, closed, spacing)
    fine, wf = fine_turn(), fine_turn.width
    gap = max(1, int(round(SPLIT_GAP / spacing)))
    offs = np.arange(-WIDE_REACH * window, WIDE_REACH * window + 1)
    out = [int(c) for c in corners]
    out_turns = [float(v) for v in turns]

    for m in (int(v) for v in ends):
        at = (m + offs) % n if closed else np.clip(m + offs, 0, n - 1)
        # (the wider turn's sign is not the end's: it is near ±180°, where either may come out)
        sign = 1.0 if fine[at].sum() > 0 else -1.0
        f = sign * fine[at]
        pair = _end_peaks(f, angle, gap, abs(wide[m]))
        # (two corners closer than 2 windows are the corner test's one corner, split_ends' case;
        # farther apart than WIDE_WIDTH × the stroke width, two corners of a glyph, no end)
        if pair is None or not 2 * window <= pair[1] - pair[0] <= WIDE_WIDTH * width / spacing:
            continue
        lo, hi = pair
        valley = lo + int(np.argmin(f[lo : hi + 1]))
        if not _square_turns(pts, closed, at, valley, sign, angle, wf):
            continue
        for k in (lo, hi):
            c = int(at[k])
            if all(_apart(c, q, n, closed) > window for q in out):
                out.append(c)
                out_turns.append(float(sign * f[k]))
    if len(out) == len(corners):
        return corners, turns
    idx = np.asarray(out, dtype=np.int64)
    order = np.argsort(idx, kind="stable")
    return idx[order], np.asarray(out_turns, dtype=np.float64)[order]


def _end_peaks(f: FloatArray, angle: float, gap: int, whole: float) -> tuple[int, int] | None:
    """A square end's two corners in its window's 1 px-chord turn ``f`` (the end's sign up), or None.

    :func:`_two_peaks` past ``angle`` with a valley under SPLIT_VALLEY, together holding
    SPLIT_SHARE of the end's turn ``whole`` (:func:`split_ends`, :func:`wide_ends`).
    """
    pair = _two_peaks(f, angle, gap, SPLIT_VALLEY)
    if pair is None or f[pair[0]] + f[pair[1]] < SPLIT_SHARE * whole:
        return None
    return pair


def _apart(a: int, b: int, n: int, closed: bool) -> int:
    """Samples between ``a`` and ``b`` of an ``n``-sample trace (around it when closed)."""
    return min((a - b) % n, (b - a) % n) if closed else abs(a - b)


def _two_peaks(f: FloatArray, floor: float, gap: int, valley: float) -> tuple[int, int] | None:
    """Two peaks of ``f`` with a valley between them (positions in order), or None.

    The two largest local maxima at least ``floor`` and ``gap`` samples apart or more, where
    the least value between them is under ``valley`` × the smaller one.
    """
    inner = np.flatnonzero((f[1:-1] >= floor) & (f[1:-1] >= f[:-2]) & (f[1:-1] >= f[2:])) + 1
    if len(inner) < 2:
        return None
    inner = inner[np.argsort(-f[inner], kind="stable")]
    a = int(inner[0])
    rest = inner[np.abs(inner - a) >= gap]
    if not len(rest):
        return None
    lo, hi = sorted((a, int(rest[0])))
    if f[lo : hi + 1].min() > valley * min(f[lo], f[hi]):
        return None
    return lo, hi


def _square_turns(
    pts: FloatArray, closed: bool, at: IntArray, valley: int, sign: float, angle: float, reach: int
) -> bool:  # fmt: skip
    """Whether the trace turns by ``angle`` twice across a corner's window, as a square end does.

    Its heading must turn by ``angle`` (the corner's way) from the window's start to its
    sample ``valley`` and again from there to the window's end (``at``: the window's
    samples; headings: chords ``reach`` samples either side).
    """
    n = len(pts)

    def heading(i: int) -> FloatArray:
        j = int(at[i])
        a, b = ((j - reach) % n, (j + reach) % n) if closed else (max(j - reach, 0), min(j + reach, n - 1))
        d: FloatArray = pts[b] - pts[a]  # (its length does not matter to the turn)
        return d

    def turn(u: FloatArray, v: FloatArray) -> float:
        return float(np.arctan2(u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1]))

    first, middle, last = heading(reach), heading(valley), heading(len(at) - 1 - reach)
    return sign * turn(first, middle) >= angle and sign * turn(middle, last) >= angle


def classical(
    pts: FloatArray,
    closed: bool,
    spacing: float,
    width: float,
    sensitivity: float,
    corner_reach: float | None = None,
) -> Salient:
    """Curvature maxima and corners by scale-space curvature and an integrated-turn test.

    ``sensitivity`` in [0, 1]: the corner angle is 100° at 0 and 10° at 1 (default 0.5: 55°).
    A corner's turn across ±(1..2) scales must pass the angle and be concentrated: across
    ±(2..4) scales it grows by less than a third (an arc's turn would double).
    ``corner_reach`` (px, default the scale) widens that window where the trace rounds
    corners over a longer stretch (a centreline, over about a stroke width).
    """
    scale = base_scale(width)
    angle = corner_angle(sensitivity)
    w = corner_window(spacing, scale, corner_reach)
    t_small = corner_turn(pts, closed, spacing, scale, corner_reach)
    t_large = polyline.turning(pts, closed, 2 * w, 4 * w)
    concentrated = np.abs(t_large) <= CONCENTRATION * np.abs(t_small)
    corner_score = np.where(concentrated & (np.abs(t_small) >= angle), np.abs(t_small), 0.0)
    fine = FineTurn(pts, closed, spacing)  # the corner tests' finer turn, computed once if any needs it
    radius = 3 * w
    corners = suppress(corner_score, closed, radius, 0.0)
    moved: dict[int, int] = {}
    if STEPS:  # a step's two opposite turns, closer than the suppression's radius: both corners
        corners, moved = steps(pts, closed, spacing, corners, corner_score, t_small, angle, w, radius, fine)
    # a thin stroke's square end, one corner to the window: its two corners again
    corners, corner_turns = (split_ends(pts, closed, spacing, corners, t_small, angle, w, fine) if SPLIT
                             else (corners, t_small[corners]))  # fmt: skip
    if SPIKE_PLACE and width >= SPIKE_MIN_WIDTH:  # a spike's tip where its finer turn peaks (see SPIKE_PLACE)
        placed = spike_tips(pts, closed, spacing, corners, corner_turns, angle, w, fine)
        if not np.array_equal(placed, corners):
            order = np.argsort(placed, kind="stable")
            corners, corner_turns = placed[order], corner_turns[order]
            keep = np.ones(len(corners), dtype=bool)
            keep[1:] = corners[1:] != corners[:-1]
            corners, corner_turns = corners[keep], corner_turns[keep]
    if moved:  # a step's corner placed at its finer turn (STEP_PLACE) scores the turn it was found by
        corner_turns = np.array([t_small[moved[int(c)]] if int(c) in moved else t for c, t in
                                 zip(corners, corner_turns, strict=True)], dtype=np.float64)  # fmt: skip
    if WIDE_ENDS:  # a square end a few windows wide, its corners not concentrated to the wider turn
        corners, corner_turns = wide_ends(pts, closed, spacing, corners, corner_turns, t_large, angle, w, width, fine)
    radius = 3 * max(1, int(round(scale / spacing)))
    # curvature maxima: prominent |κ| peaks at the detection scale, away from the corners
    k = polyline.curvature(pts, closed, scale / spacing)
    ak = np.abs(k)
    floor = 1.0 / (PEAK_FLOOR * scale)
    maxima = peaks(ak, closed, radius, height=floor, rel_prominence=PEAK_PROMINENCE)
    # scale-space persistence: a maximum must still be one at twice the scale (noise is not)
    coarse = np.abs(polyline.curvature(pts, closed, 2.0 * scale / spacing))
    persist = peaks(coarse, closed, radius, height=PERSIST * floor, rel_prominence=0.0)
    if len(maxima):
        if len(persist):
            gap = np.abs(maxima[:, None] - persist[None, :])
            if closed:
                gap = np.minimum(gap, len(pts) - gap)
            maxima = maxima[(gap <= 2 * w).any(axis=1)]
        else:
            maxima = maxima[:0]
    if len(corners) and len(maxima):
        n = len(pts)
        gap = np.abs(maxima[:, None] - corners[None, :])
        if closed:
            gap = np.minimum(gap, n - gap)
        maxima = maxima[(gap > 2 * radius).all(axis=1)]
    index = np.concatenate([corners, maxima])
    kinds = [CORNER] * len(corners) + [CURVATURE_MAX] * len(maxima)
    score = np.concatenate([
        np.clip(np.abs(corner_turns) / np.pi, 0.0, 1.0),
        np.clip(ak[maxima] * scale, 0.0, 1.0),
    ])  # fmt: skip
    order = np.argsort(index, kind="stable")
    return Salient(index=index[order], kind=[kinds[i] for i in order], score=score[order])
