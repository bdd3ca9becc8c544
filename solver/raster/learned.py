"""The learned salient-point scorer: an MLP over :func:`solver.raster.salient.features`, in ONNX.

The model file ``solver/raster/models/salient.onnx`` is produced by
``scripts/train_salient.py`` (scikit-learn, exported with skl2onnx) and run here with
onnxruntime. :func:`available` says whether this build ships it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from solver.points import FloatArray
from solver.raster import polyline, salient

MODEL = Path(__file__).resolve().parent / "models" / "salient.onnx"
#: A sample is salient where the model's probability of "none" is below 1 − SCORE_FLOOR
#: (chosen on validation sketches, seeds 100,000–100,199; see README).
SCORE_FLOOR = 0.6
#: A detection sits in the middle of the run of samples around its score's peak that reach
#: PLATEAU × the peak (within the suppression radius): the model was taught that ±1.5 px of
#: arc around a true point are that point, so its score is a plateau there and the peak may
#: fall anywhere on it (chosen on the validation sketches: F1 0.963 → 0.970).
PLATEAU = 0.7
#: Corners closer together than the suppression radius (a bar's square end, a block letter's
#: stem and foot) are found by a second suppression of the corner probability alone, within
#: 1/CORNER_DIVISOR of that radius, away from the points already found (chosen on the
#: validation sketches with blocky glyphs: F1 0.955 → 0.970, their blocky ones 0.857 → 0.946;
#: with TURN_CHECK 0.969 and 0.931).
CORNER_DIVISOR = 2
#: Whether a corner must also pass the corner angle of ``corner_sensitivity`` (the turn across
#: ±(1..2) detection scales, :func:`solver.raster.salient.corner_turn`): the API's meaning of
#: the option, which the model's probability alone did not keep (see README).
TURN_CHECK = True
_lock = threading.Lock()
_session: Any = None

#: Where a corner's score plateau has no sharp turn at its middle (TURN_CHECK), the corners are
#: the turn's extremes within the plateau that pass the angle: a step a few px deep (two
#: opposite right angles, a blocky glyph's stair) is one plateau to the model, p(corner) ≈ 1
#: across both corners and the tread between, whose middle turns by little. Until session 44
#: such a plateau gave one curvature maximum on the tread (4 of a staircase's 10 corners at
#: 4–5 px steps).
PLATEAU_TURNS = True

#: Whether a corner must also be concentrated as the classical detector's (its turn across
#: chords 2–4 windows away at most ``salient.CONCENTRATION`` × its own), or be sharp at 1 px
#: (its 1 px-chord turn peaking past the angle within a window: a square end's corner): the
#: round cap of a stroke 8 px thick or more turns past the angle across the corner test's
#: chords, and the model called its tip, or a shoulder beside it, a corner.
CAP_CHECK = True

#: Whether the second suppression (CORNER_DIVISOR) also takes each run of the corner
#: probability above SCORE_FLOOR that none of its maxima lies in: where two saturated plateaus
#: (p ≈ 1.0000, the two corners of an 8 px square end, 14 samples apart) come within the
#: suppression's window of each other, the slightly higher one's edge suppresses the other whole
#: (the outer corners of a T's 6–8 px bar ends were lost at 2 and 4 of 9 angles).
RUN_CORNERS = True
#: ... of RUN_LEAST samples or more: the model's probability has one-sample blips beside its
#: plateaus (0.98, then 0.00, then a plateau of 1.00), which made corners 2–4 px off.
RUN_LEAST = 4

#: Corners of a square end merged into one (a stroke narrower than the corner window) are
#: split again (:func:`solver.raster.salient.split_ends`), as the classical detector's are.
SPLIT = True


def available() -> bool:
    """True when the model file is present."""
    return MODEL.is_file()


def session() -> Any:
    """The onnxruntime session (created once, single-threaded: requests run in parallel)."""
    global _session
    with _lock:
        if _session is None:
            import onnxruntime as ort

            so = ort.SessionOptions()
            so.intra_op_num_threads = 1
            so.inter_op_num_threads = 1
            _session = ort.InferenceSession(str(MODEL), so, providers=["CPUExecutionProvider"])
        return _session


def scores(feats: FloatArray) -> FloatArray:
    """Class probabilities per sample: columns none, corner, curvature maximum."""
    sess = session()
    name = sess.get_inputs()[0].name
    out = sess.run(None, {name: feats.astype(np.float32)})
    return np.asarray(out[1], dtype=np.float64)


def detect(
    pts: FloatArray, closed: bool, spacing: float, width: float, sensitivity: float,
    corner_reach: float | None = None,
) -> salient.Salient:  # fmt: skip
    """Salient points by the model's scores, non-maximum suppressed at the detection scale."""
    scale = salient.base_scale(width)
    prob = scores(salient.features(pts, closed, spacing, scale))
    radius = 3 * max(1, int(round(scale / spacing)))
    score = 1.0 - prob[:, 0]
    first = [int(i) for i in salient.suppress(score, closed, radius, SCORE_FLOOR)]
    found = [centre(score, i, closed, radius, PLATEAU) for i in first]
    corner_floor = 0.5 + 0.4 * (0.5 - sensitivity)
    # a corner turns by the sensitivity's angle at least, as the classical detector's (TURN_CHECK)
    signed = salient.corner_turn(pts, closed, spacing, scale, corner_reach) if TURN_CHECK or SPLIT else None
    turn = np.abs(signed) if TURN_CHECK and signed is not None else None
    angle = salient.corner_angle(sensitivity)

    w = salient.corner_window(spacing, scale, corner_reach)
    fine = salient.FineTurn(pts, closed, spacing)  # the finer turn its tests share, computed once if any needs it
    capped = _cap_test(pts, closed, signed, angle, w, fine) if CAP_CHECK and signed is not None else None

    def sharp(i: int) -> bool:
        return turn is None or bool(turn[i] >= angle and (capped is None or capped(i)))

    single = salient.single_corner(pts, closed, spacing, signed, angle, w, fine) if signed is not None else None

    kinds: list[str] = []
    placed: list[int] = []
    for i, j in zip(first, found, strict=True):
        if prob[j, 1] < corner_floor * score[j]:
            kinds.append(salient.CURVATURE_MAX)
            placed.append(j)
        elif sharp(j):
            kinds.append(salient.CORNER)
            placed.append(j)
        elif PLATEAU_TURNS and single is not None and signed is not None and (
                turns := [t for t in _plateau_turns(score, signed, single, i, closed, radius, angle) if t not in placed]):
            kinds.extend([salient.CORNER] * len(turns))
            placed.extend(turns)
        else:
            kinds.append(salient.CURVATURE_MAX)
            placed.append(j)
    found = placed
    # corners within the radius of each other (CORNER_DIVISOR): the ones the first pass suppressed
    near = max(2, radius // CORNER_DIVISOR)
    n = len(pts)
    second = [int(i) for i in salient.suppress(prob[:, 1], closed, near, SCORE_FLOOR)]
    if RUN_CORNERS:
        second = sorted(second + _unseen_runs(prob[:, 1], closed, second))
    for i in second:
        j = centre(prob[:, 1], int(i), closed, near, PLATEAU)
        stepped = False
        if sharp(j):
            candidates = [j]
        elif PLATEAU_TURNS and single is not None and signed is not None:
            candidates = _plateau_turns(prob[:, 1], signed, single, int(i), closed, near, angle)
            stepped = True
        else:
            continue
        for j in candidates:
            at = np.asarray(found, dtype=np.int64)
            if stepped and signed is not None:
                # a step's corner: only a point found where the turn has its sign takes it
                # (its partner, of the other sign, may lie as close as the step is deep)
                at = at[signed[at] * signed[j] > 0]
                if j in found:
                    continue
            gap = np.abs(at - j)
            if closed:
                gap = np.minimum(gap, n - gap)
            if not len(gap) or int(gap.min()) > near:
                found.append(j)
                kinds.append(salient.CORNER)
    if SPLIT and signed is not None:
        corners = np.sort(np.asarray([i for i, k in zip(found, kinds, strict=True) if k == salient.CORNER],
                                     dtype=np.int64))  # fmt: skip
        split, _ = salient.split_ends(pts, closed, spacing, corners, signed, angle, w, fine)
        if not np.array_equal(split, corners):  # split, merged, or a close pair placed again (PAIR_PLACE)
            rest = [(i, k) for i, k in zip(found, kinds, strict=True) if k != salient.CORNER]
            found = [*(int(i) for i in split), *(i for i, _ in rest)]
            kinds = [salient.CORNER] * len(split) + [k for _, k in rest]
    order = np.argsort(np.asarray(found, dtype=np.int64), kind="stable")
    idx = np.asarray(found, dtype=np.int64)[order]
    return salient.Salient(index=idx, kind=[kinds[k] for k in order], score=score[idx])


def _unseen_runs(p: FloatArray, closed: bool, seen: list[int]) -> list[int]:
    """The middle of each run of ``p`` above SCORE_FLOOR, RUN_LEAST samples or more, that holds none of ``seen`` (RUN_CORNERS)."""
    n = len(p)
    above = p > SCORE_FLOOR
    if not above.any() or above.all():
        return []
    # runs as (start, end); a closed trace's run across its first sample is one run
    shift = int(np.flatnonzero(~above)[0]) if closed else 0
    ring = np.roll(above, -shift) if closed else above
    edges = np.diff(np.concatenate([[0], ring.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    taken = np.zeros(n, dtype=bool)
    taken[np.asarray(seen, dtype=np.int64)] = True
    out = []
    for a, b in zip(starts, ends, strict=True):
        at = (np.arange(a, b) + shift) % n
        if b - a >= RUN_LEAST and not taken[at].any():
            out.append(int(at[(b - a) // 2]))
    return out


def _cap_test(
    pts: FloatArray, closed: bool, signed: FloatArray, angle: float, window: int, fine: salient.FineTurn
) -> Callable[[int], bool]:  # fmt: skip
    """Whether a sample may be a corner by CAP_CHECK: its turn concentrated, or its 1 px-chord turn peaking past ``angle``."""
    n = len(pts)
    wide = polyline.turning(pts, closed, 2 * window, 4 * window)
    offs = np.arange(-window, window + 1)

    def ok(i: int) -> bool:
        if abs(wide[i]) <= salient.CONCENTRATION * abs(signed[i]):
            return True
        at = (i + offs) % n if closed else np.clip(i + offs, 0, n - 1)
        return bool((np.sign(signed[i]) * fine()[at]).max() >= angle)

    return ok


def _plateau_turns(score: FloatArray, turn: FloatArray, single: Callable[[int], int | None], i: int, closed: bool,
                   radius: int, angle: float) -> list[int]:  # fmt: skip
    """The corners of the plateau around ``i`` (PLATEAU_TURNS): its largest turn of each sign past ``angle``.

    ``turn`` is the corner test's signed turn per sample; each such turn's peak (uphill from
    the plateau's extreme) must be a sharp single corner (``single``:
    :func:`solver.raster.salient.single_corner`; a spike's tip, turning past twice the angle,
    is not), and the corner is placed where that says (``salient.STEP_PLACE``). Empty where
    none is (the curvature maximum stays).
    """
    lo, hi = _run(score, i, closed, radius, PLATEAU)
    n = len(score)
    at = np.arange(i - lo, i + hi + 1) % n if closed else np.arange(i - lo, i + hi + 1)
    seen = turn[at]
    out = []
    for sign, k in ((1.0, int(np.argmax(seen))), (-1.0, int(np.argmin(seen)))):
        if sign * seen[k] < angle:
            continue
        top = _climb(sign * turn, int(at[k]), closed)
        if (sharp_at := single(top)) is not None:
            out.append(sharp_at if salient.STEP_PLACE else top)
    return sorted(set(out))


def _climb(f: FloatArray, i: int, closed: bool) -> int:
    """From ``i`` uphill along ``f`` to its local maximum (a plateau's extreme may lie on its edge)."""
    n = len(f)
    while True:
        step = 0
        for d in (-1, 1):
            j = i + d
            if closed:
                j %= n
            elif not 0 <= j < n:
                continue
            if f[j] > f[i] and (not step or f[j] > f[(i + step) % n]):
                step = d
        if not step:
            return i
        i = (i + step) % n if closed else i + step


def _run(score: FloatArray, i: int, closed: bool, radius: int, frac: float) -> tuple[int, int]:
    """How far the run around ``i`` where ``score`` ≥ ``frac`` × score[i] reaches back and on (± ``radius``)."""
    n = len(score)
    level = frac * score[i]
    lo = 0
    while lo < radius and (closed or i - lo - 1 >= 0) and score[(i - lo - 1) % n] >= level:
        lo += 1
    hi = 0
    while hi < radius and (closed or i + hi + 1 < n) and score[(i + hi + 1) % n] >= level:
        hi += 1
    return lo, hi


def centre(score: FloatArray, i: int, closed: bool, radius: int, frac: float) -> int:
    """The middle sample of the run around ``i`` where ``score`` ≥ ``frac`` × score[i] (± ``radius``)."""
    lo, hi = _run(score, i, closed, radius, frac)
    j = int(round(i + (hi - lo) / 2.0))
    return j % len(score) if closed else j
