"""Train the learned salient-point scorer and export it to ``solver/raster/models/salient.onnx``.

Reproducible: the sketches come from seeds 0..N-1 of :mod:`scripts.synthetic` (the held-out
evaluation in ``bench/vectorize.py`` uses seeds from 100,000 on, never trained on), the MLP
(scikit-learn, fixed ``random_state``, one BLAS thread) is exported with skl2onnx (opset 17,
no ZipMap), and ``--check`` rebuilds the model and compares it byte for byte with the file.

Labels per trace sample (the features of :func:`solver.raster.salient.features`):
1 = within 1.5 px of a corner, 2 = within 1.5 px of a curvature maximum, 0 = farther than
3 px from every true and ignored point; samples in between are left out (ambiguous).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import synthetic  # noqa: E402

from solver.raster import outline, salient  # noqa: E402
from solver.raster.learned import MODEL  # noqa: E402
from solver.raster.pipeline import VectorizeOptions, outline_traces  # noqa: E402

TRAIN_SEEDS = range(0, 400)
NEGATIVES_PER_POSITIVE = 4


def samples(seeds: range) -> tuple[np.ndarray, np.ndarray]:
    """Features and labels of every trace sample of the sketches ``seeds``."""
    opts = VectorizeOptions(mode="outline")
    xs, ys = [], []
    for seed in seeds:
        sk = synthetic.make(seed)
        for pts, width in outline_traces(sk.image, opts):
            scale = salient.base_scale(width * opts.smoothing * 3.0)
            feats = salient.features(pts, True, outline.SPACING, scale)
            label = np.zeros(len(pts), np.int64)
            unsure = np.zeros(len(pts), bool)
            for cls, group in ((1, sk.corners), (2, sk.maxima)):
                for q in group.reshape(-1, 2):
                    d = np.hypot(*(pts - q).T)
                    label[d <= 1.5] = cls
                    unsure |= (d > 1.5) & (d <= 3.0)
            for q in sk.ignore.reshape(-1, 2):
                unsure |= np.hypot(*(pts - q).T) <= 3.0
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
    print(f"training on {len(y)} samples: {np.bincount(y).tolist()} (none, corner, maximum)")
    with threadpool_limits(1):
        model = make_pipeline(
            StandardScaler(),
            MLPClassifier(hidden_layer_sizes=(24, 12), alpha=1e-3, max_iter=400, random_state=0),
        )
        model.fit(x, y)
    print(f"training accuracy {model.score(x, y):.4f}")
    onx = to_onnx(model, x[:1].astype(np.float32), target_opset=17, options={"zipmap": False})
    onx.producer_version = ""
    return bytes(onx.SerializeToString())


def main() -> int:
    """Train and write the model, or (``--check``) verify that the committed one is what training gives."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="rebuild and compare with the committed model")
    args = parser.parse_args()
    data = train()
    if args.check:
        same = MODEL.is_file() and MODEL.read_bytes() == data
        print(f"{MODEL.relative_to(ROOT)}: {'rebuilt identically' if same else 'DIFFERS from the rebuild'}")
        return 0 if same else 1
    MODEL.parent.mkdir(parents=True, exist_ok=True)
    MODEL.write_bytes(data)
    print(f"wrote {MODEL.relative_to(ROOT)} ({len(data)} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
