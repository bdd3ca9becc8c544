"""Train the learned salient-point scorer and export it to ``solver/raster/models/salient.onnx``.

Reproducible: the sketches come from seeds 0..1199 of :mod:`scripts.synthetic`; seeds
100,000–100,199 are the validation set the detection constants were chosen on
(``learned.SCORE_FLOOR``, the classical detector's floors) and the held-out evaluation of
``bench/vectorize.py`` uses seeds 200,000–200,199, never trained or tuned on; the MLP
(scikit-learn, fixed ``random_state``, one BLAS thread) is exported with skl2onnx (opset 17,
no ZipMap), and ``--check`` rebuilds the model and compares it byte for byte with the file.

Labels per trace sample (the features of :func:`solver.raster.salient.features`): each true
point belongs to its nearest trace sample (if within 3 px, or 3/4 of the stroke width on a
centreline, which cuts corners); 1 = within 1.5 px of arc of a corner's sample, 2 = of a
curvature maximum's, 0 = farther than 3 px of arc from every true point and 8 px from every
ignored one; samples in between are left out (ambiguous).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
from pathlib import Path

# one thread everywhere, before numpy loads its BLAS: a reproducible build
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
#: ... and no AVX-512 code paths in numpy, OpenCV and OpenBLAS, whatever the machine has:
#: their AVX-512 kernels round a few of the sketches' features (and the training's sums)
#: differently, so on an AVX-512 machine (session 19) the features' hash changed and the
#: rebuilt MLP's weights moved by up to 3e-8. With these pins the committed model rebuilds
#: identically there too (each pin alone did not suffice). A feature the machine lacks is
#: skipped (numpy silently, OpenCV with a line on stderr).
SIMD_PINS = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
    "OPENCV_CPU_DISABLE": "AVX512F",
    "OPENBLAS_CORETYPE": "Haswell",
}
for _var, _value in SIMD_PINS.items():
    os.environ.setdefault(_var, _value)

import cv2  # noqa: E402
import numpy as np  # noqa: E402

cv2.setNumThreads(1)  # OpenCV's own pool too (tracing the sketches)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import synthetic  # noqa: E402

from solver.raster import outline, salient  # noqa: E402
from solver.raster.learned import MODEL  # noqa: E402
from solver.raster.pipeline import VectorizeOptions, traces  # noqa: E402

TRAIN_SEEDS = range(0, 1200)
NEGATIVES_PER_POSITIVE = 4


def _around(pts: np.ndarray, closed: bool, reach: float, q: np.ndarray, half_px: float) -> np.ndarray:
    """Samples within ``half_px`` of arc of the one nearest to ``q`` (none if that is beyond ``reach``)."""
    n = len(pts)
    d = np.hypot(*(pts - q).T)
    j = int(np.argmin(d))
    if d[j] > reach:
        return np.zeros(n, bool)
    gap = np.abs(np.arange(n) - j)
    if closed:
        gap = np.minimum(gap, n - gap)
    return np.asarray(gap * outline.SPACING <= half_px)


def samples(seeds: range) -> tuple[np.ndarray, np.ndarray]:
    """Features and labels of every trace sample of the sketches ``seeds`` (outlines and centrelines)."""
    xs, ys = [], []
    for seed in seeds:
        sk = synthetic.make(seed)
        opts = VectorizeOptions(mode=sk.mode)
        for tr in traces(sk.image, opts)[1]:
            pts = tr.points
            scale = salient.base_scale(tr.width * opts.smoothing * 3.0)
            feats = salient.features(pts, tr.closed, outline.SPACING, scale)
            n = len(pts)
            label = np.zeros(n, np.int64)
            unsure = np.zeros(n, bool)
            # a true point belongs to its nearest trace sample if that is within reach (a centreline
            # cuts a thick stroke's corner by up to about half the width); labels run along the trace
            reach = max(3.0, 0.75 * tr.width) if tr.kind == "centerline" else 3.0
            for cls, group in ((1, sk.corners), (2, sk.maxima)):
                for q in group.reshape(-1, 2):
                    label[_around(pts, tr.closed, reach, q, 1.5)] = cls
                    unsure |= _around(pts, tr.closed, reach, q, 3.0)
            for q in sk.ignore.reshape(-1, 2):
                unsure |= _around(pts, tr.closed, reach, q, synthetic.IGNORE_RADIUS)
            keep = ~unsure | (label > 0)
            xs.append(feats[keep])
            ys.append(label[keep])
    return np.vstack(xs), np.concatenate(ys)


def train() -> bytes:
    """The ONNX bytes of a freshly trained model."""
    from skl2onnx import to_onnx
    from sklearn.neural_network import MLPClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from threadpoolctl import threadpool_limits

    x, y = samples(TRAIN_SEEDS)
    rng = np.random.default_rng(0)
    pos = np.flatnonzero(y > 0)
    neg = np.flatnonzero(y == 0)
    neg = rng.choice(neg, size=min(len(neg), NEGATIVES_PER_POSITIVE * len(pos)), replace=False)
    pick = np.sort(np.concatenate([pos, neg]))
    x, y = x[pick], y[pick]
    print(f"training on {len(y)} samples: {np.bincount(y).tolist()} (none, corner, maximum); "
          f"features sha1 {hashlib.sha1(np.ascontiguousarray(x).tobytes()).hexdigest()[:16]}")
    with threadpool_limits(1):
        model = make_pipeline(
            StandardScaler(),
            MLPClassifier(hidden_layer_sizes=(32, 16), alpha=1e-3, max_iter=400, random_state=0),
        )
        model.fit(x, y)
    print(f"training accuracy {model.score(x, y):.4f}")
    onx = to_onnx(model, x[:1].astype(np.float32), target_opset=17, options={"zipmap": False})
    onx.producer_version = ""
    return bytes(onx.SerializeToString())


def _report_difference(committed: bytes, rebuilt: bytes) -> None:
    """Where two builds differ: per weight tensor the largest change, or the graph itself."""
    import onnx
    from onnx import numpy_helper

    a, b = onnx.load_from_string(committed), onnx.load_from_string(rebuilt)
    wa = {t.name: numpy_helper.to_array(t) for t in a.graph.initializer}
    wb = {t.name: numpy_helper.to_array(t) for t in b.graph.initializer}
    if wa.keys() != wb.keys() or any(wa[k].shape != wb[k].shape for k in wa):
        print("  the graphs differ (tensor names or shapes)")
        return
    for k in sorted(wa):
        delta = float(np.max(np.abs(wa[k].astype(np.float64) - wb[k].astype(np.float64)))) if wa[k].size else 0.0
        if delta:
            print(f"  {k}: max |change| {delta:.3g}")
    a.graph.ClearField("initializer")
    b.graph.ClearField("initializer")
    if a.SerializeToString() != b.SerializeToString():
        print("  the graphs differ outside the weights")


def main() -> int:
    """Train and write the model, or (``--check``) verify that the committed one is what training gives."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="rebuild and compare with the committed model")
    args = parser.parse_args()
    data = train()
    if args.check:
        same = MODEL.is_file() and MODEL.read_bytes() == data
        print(f"{MODEL.relative_to(ROOT)}: {'rebuilt identically' if same else 'DIFFERS from the rebuild'}")
        if not same and MODEL.is_file():
            _report_difference(MODEL.read_bytes(), data)
        return 0 if same else 1
    MODEL.parent.mkdir(parents=True, exist_ok=True)
    MODEL.write_bytes(data)
    print(f"wrote {MODEL.relative_to(ROOT)} ({len(data)} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
