"""Salient points on held-out synthetic sketches, and the learned model's reproducibility."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver.raster import learned

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import synthetic  # noqa: E402

#: a slice of the bench's held-out seeds (training uses 0..1199)
SEEDS = range(200_000, 200_040)


def f1_of(detector: str) -> float:
    tp = fp = fn = 0
    for seed in SEEDS:
        sk = synthetic.make(seed)
        a, b, c = synthetic.f1(synthetic.detected(sk, detector)[0], sk)
        tp, fp, fn = tp + a, fp + b, fn + c
    return 2 * tp / max(2 * tp + fp + fn, 1)


@pytest.mark.parametrize(("detector", "bound"), [("classical", 0.9), ("learned", 0.9)])
def test_salient_f1_at_3px_on_held_out_sketches(detector, bound):
    # the bench prints the full held-out figure (200 sketches); here a 40-sketch slice
    assert f1_of(detector) >= bound


def test_the_model_ships_and_loads():
    assert learned.available()
    assert learned.MODEL.stat().st_size < 64 * 1024
    probs = learned.scores(np.zeros((3, 15)))
    assert probs.shape == (3, 3) and np.allclose(probs.sum(axis=1), 1.0, atol=1e-5)


def test_the_training_script_rebuilds_the_committed_model_byte_for_byte(tmp_path):
    # its own numba cache (kernels compiled afresh, as on a clean machine, not loaded from a
    # cache other processes of this run are writing) and a fixed hash seed: clean-clone
    # runs have differed here now and then without them (sessions 4, 5; never reproduced alone)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "PYTHONHASHSEED": "0"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train_salient.py"), "--check"],
        capture_output=True, text=True, timeout=900, cwd=ROOT, env=env,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "rebuilt identically" in proc.stdout


def test_synthetic_sketches_are_reproducible():
    a, b = synthetic.make(7), synthetic.make(7)
    assert np.array_equal(a.image, b.image) and np.array_equal(a.maxima, b.maxima)
    assert len(a.corners) + len(a.maxima) > 0


def test_blocky_sketches_are_right_angled_outlines_with_their_vertices_on_the_ink_edge():
    """The generator's blocky glyphs (one sketch in seven, synthetic.BLOCKY): every vertex turns
    by 90° and lies on the traced outline, so that its truth is where a viewer sees corners."""
    from solver.raster.pipeline import VectorizeOptions, traces

    seeds = [s for s in range(200_000, 200_200) if np.random.default_rng([s, 2]).random() < synthetic.BLOCKY]
    assert 15 <= len(seeds) <= 45  # about one in seven
    for seed in seeds[:12]:
        sk = synthetic.make(seed)
        assert sk.kind == "blocky" and sk.mode == "outline" and len(sk.maxima) == 0
        v = sk.corners
        assert len(v) >= 4 and len(v) % 2 == 0
        a, b = np.roll(v, 1, axis=0) - v, np.roll(v, -1, axis=0) - v
        cos = (a * b).sum(axis=1) / (np.hypot(*a.T) * np.hypot(*b.T))
        assert np.abs(cos).max() < 1e-9, seed
        outline = np.vstack([tr.points for tr in traces(sk.image, VectorizeOptions(mode="outline"))[1]])
        d = np.hypot(*(outline[None, :, :] - v[:, None, :]).transpose(2, 0, 1)).min(axis=1)
        # the trace cuts a corner by ~0.6 px (anti-aliasing, blur), more where it is blurred most
        assert np.median(d) < 0.9 and d.max() < 1.5, (seed, d)


def test_a_detection_sits_in_the_middle_of_its_score_plateau():
    score = np.zeros(40)
    score[10:17] = [0.5, 0.8, 0.9, 0.95, 0.9, 0.85, 0.75]  # peak at 13, plateau (>= 0.7 x) 11..16
    assert learned.centre(score, 13, False, 9, 0.7) == 14
    assert learned.centre(score, 13, False, 1, 0.7) == 13  # the radius bounds the run
    ring = np.roll(score, -12)  # the plateau wraps around the end of a closed trace
    assert learned.centre(ring, 1, True, 9, 0.7) == 2
    assert learned.centre(score[13:], 0, False, 9, 0.7) == 2  # an open trace's end clips it


def test_the_turn_across_each_sample_is_the_gathered_windows_turn_bit_for_bit():
    """``polyline.turning`` takes its window ends as slices of a padded copy (session 26); its
    values are the ones of the index gathers it replaced (wrapped for closed traces, clipped at
    the ends for open ones), number for number: the detectors' corners and the learned model's
    features depend on them."""
    from solver.raster import polyline

    def gathered(pts, closed, inner, outer):
        n = len(pts)
        idx = np.arange(n)
        if closed:
            a0, a1 = pts[(idx - outer) % n], pts[(idx - inner) % n]
            b0, b1 = pts[(idx + inner) % n], pts[(idx + outer) % n]
        else:
            a0, a1 = pts[np.maximum(idx - outer, 0)], pts[np.maximum(idx - inner, 0)]
            b0, b1 = pts[np.minimum(idx + inner, n - 1)], pts[np.minimum(idx + outer, n - 1)]
        a, b = a1 - a0, b1 - b0
        out = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1))
        if not closed:
            out[(np.hypot(a[:, 0], a[:, 1]) == 0) | (np.hypot(b[:, 0], b[:, 1]) == 0)] = 0.0
        return out

    rng = np.random.default_rng(26)
    for n in (3, 7, 40, 500):
        pts = np.cumsum(rng.normal(size=(n, 2)), axis=0)
        for closed in (True, False):
            for inner, outer in ((0, 1), (1, 2), (3, 6), (5, 7), (n // 2, n), (n, n + 3), (2, 3 * n)):
                got = polyline.turning(pts, closed, inner, outer)
                want = gathered(pts, closed, inner, outer)
                assert np.array_equal(got, want), (n, closed, inner, outer)
    # the detectors' use: a sample trace at their window sizes
    assert np.abs(polyline.turning(pts, True, 6, 12)).max() > 0.1


def test_peaks_are_scipys_find_peaks_on_the_padded_trace():
    """``salient.peaks`` (compiled, session 39) finds the indices ``scipy.signal.find_peaks``
    found (the code it replaced, here as the reference): the padding of closed traces, the
    height floor, the distance rule (highest first, ties in np.argsort's order), prominence
    relative to height, on smooth, noisy, quantised (plateaus, ties) and short signals."""
    from scipy.signal import find_peaks

    from solver.raster import salient

    def reference(values, closed, distance, height, rel):
        n = len(values)
        if n < 3:
            return np.zeros(0, np.int64)
        pad = min(n, 3 * distance + 2) if closed else 0
        ext = np.concatenate([values[n - pad :], values, values[:pad]]) if closed else values
        found, props = find_peaks(ext, height=height, distance=max(1, distance),
                                  prominence=0.0 if rel > 0.0 else None)  # fmt: skip
        if rel > 0.0:
            found = found[props["prominences"] >= rel * props["peak_heights"]]
        found = found - pad
        return np.unique(found[(found >= 0) & (found < n)]).astype(np.int64)

    rng = np.random.default_rng(39)
    cases = 0
    for n in (1, 2, 3, 4, 7, 12, 40, 66, 300):
        for kind in ("smooth", "noise", "steps", "ties"):
            t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
            if kind == "smooth":
                v = np.abs(np.sin(3 * t) + 0.3 * np.sin(11 * t + rng.uniform(0, 6)))
            elif kind == "noise":
                v = rng.uniform(0.0, 1.0, n)
            elif kind == "steps":
                v = np.round(rng.uniform(0.0, 4.0, n))  # plateaus of equal values
            else:
                v = np.tile([0.0, 1.0, 1.0, 0.5], n // 4 + 1)[:n]  # equal peaks, ties for the distance rule
            for closed in (True, False):
                for distance in (1, 2, 3, 9, 40):
                    for height in (0.0, 0.4):
                        for rel in (0.0, 0.6):
                            got = salient.peaks(v, closed, distance, height, rel)
                            want = reference(v, closed, distance, height, rel)
                            assert got.dtype == np.int64 and np.array_equal(got, want), (n, kind, closed, distance,
                                                                                           height, rel)  # fmt: skip
                            cases += len(want)
    assert cases > 1000  # the cases found peaks to compare
