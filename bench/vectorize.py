"""Vectorize benchmark: kcurve vs potrace (Debian ``potrace``) and VTracer (PyPI ``vtracer``).

Every tool's SVG is measured by the same code in the same run, on every image of
../shared/raster-samples/ (outline mode, the mode the other tools have):

- segments: drawing commands in the SVG paths (moves and zero-length closes not counted);
- IoU of the re-rasterised ink (even-odd, pixel centres) with the image's ink (gray < 128);
- mean and max boundary distance, px: between the SVG's boundary (sampled every 0.1 px) and
  the image's sub-pixel iso-contour at gray 127.5 (skimage.measure.find_contours), the mean
  of the two directed means, and the Hausdorff distance;
- ms: potrace as a whole process (as a user runs it), VTracer and kcurve in process; the
  least of ``REPEATS`` (5) runs after a warm one. Below the table, sk_horse with the
  defaults again, its pieces refined on one thread and on ``KCURVE_FIT_THREADS`` (default 2)
  in alternated runs (least of 20 each), and with every API default (``mode`` auto, which
  thins each component to classify it) against outline mode (least of 10 each), and
  ``simplify`` with its removals and polishes compiled against the Python code (least of 5).

After the table, a page of ~1,200 small glyph outlines (:func:`text_page`: kcurve against
potrace, and against kcurve with every piece on the fit threads), then the same measures
totalled over SYNTHETIC_OUTLINES (60) held-out synthetic sketches (``scripts/synthetic.py``;
one run each, outline mode), for a view wider than five images.

``kcurve`` runs with the defaults (tolerance 1 px); ``kcurve-s`` adds ``simplify``;
``kcurve-t`` fits the εκ-curves of the trigonometric basis (``family: epsilon-trig``, a =
0.75) with the other defaults.

Targets (issue 4): mean boundary within potrace's + 0.05 px with no more segments than
potrace; kcurve's sk_horse end to end within 25 ms. Run: ``.venv/bin/python bench/vectorize.py``.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy.spatial import cKDTree
from skimage.draw import polygon as fill_polygon
from skimage.measure import find_contours

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SHARED = Path(os.environ.get("KCURVE_SHARED", ROOT.parent / "shared"))
SAMPLES = SHARED / "raster-samples"

from solver.raster.pipeline import VectorizeOptions, vectorize  # noqa: E402


def svg_rings(svg: str) -> tuple[list[np.ndarray], int]:
    """Closed rings (each sampled every ~0.1 px) of every path in an SVG, and its segment count."""
    from svgelements import SVG, Close, Move, Path

    # potrace sizes its page in pt over a viewBox in px: drop the unit so 1 unit = 1 image px
    svg = re.sub(r'(width|height)="([0-9.]+)pt"', r'\1="\2"', svg)
    doc = SVG.parse(io.StringIO(svg), reify=True)
    rings: list[np.ndarray] = []
    segments = 0
    for el in doc.elements():
        if not isinstance(el, Path):
            continue
        for sub in el.as_subpaths():
            pts = []
            for seg in sub:
                if isinstance(seg, Move):
                    continue
                length = seg.length(error=1e-3)
                if isinstance(seg, Close) and length < 1e-9:
                    continue
                segments += 1
                n = max(2, int(np.ceil(length / 0.1)))
                t = np.linspace(0.0, 1.0, n, endpoint=False)
                pts.append(np.array([[p.x, p.y] for p in (seg.point(v) for v in t)]))
            if pts:
                rings.append(np.vstack(pts))
    return rings, segments


def measure(svg: str, gray: np.ndarray) -> dict[str, float]:
    """Segments, IoU, mean and max boundary distance of an SVG against the image."""
    rings, segments = svg_rings(svg)
    h, w = gray.shape
    mask = np.zeros((h, w), bool)
    for r in rings:
        rr, cc = fill_polygon(r[:, 1] - 0.5, r[:, 0] - 0.5, shape=(h, w))
        part = np.zeros((h, w), bool)
        part[rr, cc] = True
        mask ^= part
    ink = gray < 128
    iou = float((mask & ink).sum() / max((mask | ink).sum(), 1))
    ref = [c[:, ::-1] + 0.5 for c in find_contours(np.pad(gray.astype(float), 1, constant_values=255), 127.5)]
    ref = [c - 1.0 for c in ref]
    ref_pts = np.vstack([resample(c, 0.1) for c in ref])
    out_pts = np.vstack(rings) if rings else np.zeros((1, 2))
    d_out, _ = cKDTree(ref_pts).query(out_pts)
    d_ref, _ = cKDTree(out_pts).query(ref_pts)
    return {"segments": segments, "iou": iou, "mean": 0.5 * (d_out.mean() + d_ref.mean()),
            "max": max(d_out.max(), d_ref.max())}  # fmt: skip


def resample(c: np.ndarray, step: float) -> np.ndarray:
    seg = np.hypot(*np.diff(c, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    u = np.arange(0.0, s[-1], step)
    return np.column_stack([np.interp(u, s, c[:, 0]), np.interp(u, s, c[:, 1])])


#: Every tool's time is the least of REPEATS runs after a warm one: this machine's run-to-run
#: swings (2 shared cores) reach 2× on a single run, the least of several is what the code costs.
REPEATS = int(os.environ.get("KCURVE_BENCH_REPEATS", "5"))


def _least_ms(run: Callable[[], str]) -> tuple[str, float]:
    """``run()``'s answer, and the least of REPEATS timed calls (ms) after an untimed one."""
    out = run()
    best = np.inf
    for _ in range(REPEATS):
        t = time.perf_counter()
        out = run()
        best = min(best, (time.perf_counter() - t) * 1e3)
    return out, best


def _potrace_in(tmp: str, gray: np.ndarray) -> Callable[[], str]:
    """A call of potrace on ``gray`` (ink < 128) written as a PBM into ``tmp``: its SVG."""
    pbm = Path(tmp) / "in.pbm"
    out = Path(tmp) / "out.svg"
    ok, buf = cv2.imencode(".pbm", np.where(gray < 128, 0, 255).astype(np.uint8))
    pbm.write_bytes(buf.tobytes())

    def run() -> str:
        subprocess.run(["potrace", "-s", "-o", str(out), str(pbm)], check=True)
        return out.read_text()

    return run


def run_potrace(gray: np.ndarray) -> tuple[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        return _least_ms(_potrace_in(tmp, gray))


def _vtracer_of(gray: np.ndarray) -> Callable[[], str]:
    """A call of VTracer on ``gray`` (ink < 128, as a PNG): its SVG."""
    import vtracer

    ok, buf = cv2.imencode(".png", np.where(gray < 128, 0, 255).astype(np.uint8))
    data = buf.tobytes()
    return lambda: str(vtracer.convert_raw_image_to_svg(data, img_format="png", colormode="binary", mode="spline"))


def run_vtracer(gray: np.ndarray) -> tuple[str, float]:
    return _least_ms(_vtracer_of(gray))


def run_kcurve(gray: np.ndarray, simplify: bool = False, family: str = "kappa") -> tuple[str, float]:
    opts = VectorizeOptions(mode="outline", simplify=simplify, family=family)
    return _least_ms(lambda: vectorize(gray, opts)["svg"])


def run_kcurve_simplified(gray: np.ndarray) -> tuple[str, float]:
    return run_kcurve(gray, simplify=True)


def run_kcurve_trig(gray: np.ndarray) -> tuple[str, float]:
    return run_kcurve(gray, family="epsilon-trig")


HELD_OUT = range(200_000, 200_200)


def _sample(segments: list[dict]) -> np.ndarray:
    t = np.linspace(0.0, 1.0, 64)[:, None]
    out = []
    for s in segments:
        c = np.asarray(s["points"], dtype=float)
        if len(c) == 2:
            out.append(c[0] + (c[1] - c[0]) * t)
        else:
            out.append((1 - t) ** 2 * c[0] + 2 * t * (1 - t) * c[1] + t**2 * c[2])
    return np.vstack(out)


def centerlines() -> None:
    """Centreline mode against the ground-truth centrelines (which put pixel centres at integers: +0.5)."""
    import json

    truth = json.loads((SAMPLES / "ground_truth.json").read_text())
    print(
        "\ncentrelines (mode=centerline) against ground truth; distance of the fitted curve to the true centreline:"
    )
    for name in ("syn_sketch_junctions", "syn_wobbly_loop", "syn_circles"):
        gt = truth[name]
        if "centerline" in gt:
            lines = [np.asarray(c, float) + 0.5 for c in gt["centerline"]]
        else:  # circles: [[cx, cy], r, width]
            a = np.linspace(0, 2 * np.pi, 2000)
            lines = [
                np.column_stack([cx + 0.5 + r * np.cos(a), cy + 0.5 + r * np.sin(a)])
                for (cx, cy), r, _ in gt["circles"]
            ]
        ref = np.vstack([resample(c, 0.1) for c in lines])
        gray = cv2.imread(str(SAMPLES / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
        vectorize(gray, VectorizeOptions(mode="centerline"))  # warm
        t = time.perf_counter()
        res = vectorize(gray, VectorizeOptions(mode="centerline"))
        ms = (time.perf_counter() - t) * 1e3
        d = np.concatenate([cKDTree(ref).query(_sample(p["segments"]))[0] for p in res["paths"]])
        ends = [p["points"][k]["kind"] for p in res["paths"] if not p["closed"] for k in (0, -1)]
        print(f"  {name:22} strokes {len(res['paths'])} ({sum(p['closed'] for p in res['paths'])} closed), "
              f"ends on junctions {ends.count('junction')}, crossings passed {len(res['junctions'])}, "
              f"corners {sum(q['kind'] == 'corner' for p in res['paths'] for q in p['points'])}; "
              f"mean {d.mean():.3f} px, max {d.max():.2f} px; {res['segments']} segments, {ms:.0f} ms")  # fmt: skip


def salient_f1() -> None:
    """Salient-point F1 at 3 px of both detectors on held-out synthetic sketches (never trained on), and kinds.

    F1 matches positions only; the kind line says how many matched true corners came out as
    corners and true maxima as curvature maxima (a maximum taken for a corner breaks the tangent).
    """
    sys.path.insert(0, str(ROOT / "scripts"))
    import synthetic

    sketches = [synthetic.make(s) for s in HELD_OUT]
    blocky = sum(sk.kind == "blocky" for sk in sketches)
    print(f"\nsalient points on {len(HELD_OUT)} held-out synthetic sketches (seeds {HELD_OUT.start}..{HELD_OUT.stop - 1},"
          f" {blocky} of them blocky glyphs, of the rest {synthetic.STROKES:.0%} strokes; training uses 0..1199),"
          " F1 at 3 px (by mode and by kind):")  # fmt: skip
    for detector, target in (("classical", 0.93), ("learned", 0.95)):
        tp = fp = fn = 0
        ms = 0.0
        samples = 0
        per_mode: dict[str, list[int]] = {}
        kind_right = np.zeros(4, dtype=int)
        for sk in sketches:
            t = time.perf_counter()
            found, kinds, n = synthetic.detected_kinds(sk, detector)
            ms += (time.perf_counter() - t) * 1e3
            samples += n
            kind_right += synthetic.kind_counts(found, kinds, sk)
            a, b, c = synthetic.f1(found, sk)
            tp, fp, fn = tp + a, fp + b, fn + c
            for key in (sk.mode, sk.kind):
                acc = per_mode.setdefault(key, [0, 0, 0])
                acc[0] += a
                acc[1] += b
                acc[2] += c
        p, r = tp / max(tp + fp, 1), tp / max(tp + fn, 1)
        f1 = 2 * p * r / max(p + r, 1e-12)
        modes = ", ".join(
            f"{m} {2 * a / max(2 * a + b + c, 1):.3f}" for m, (a, b, c) in sorted(per_mode.items())
        )
        print(f"  {detector:9} precision {p:.3f} recall {r:.3f} F1 {f1:.3f} (target {target}: "
              f"{'met' if f1 >= target else 'NOT met'}; {modes}); {ms / samples * 800:.2f} ms per 800 trace "
              "samples, tracing included")  # fmt: skip
        cc, cn, mm, mn = kind_right
        print(f"  {'':9} kinds of the points found: corners as corners {cc}/{cn} ({cc / max(cn, 1):.0%}), "
              f"curvature maxima as maxima {mm}/{mn} ({mm / max(mn, 1):.0%}); F1 counts positions only")  # fmt: skip


def _outline_table() -> None:
    """Every sample image, every tool, one metric."""
    images = sorted(SAMPLES.glob("*.png"))
    tools = [("kcurve", run_kcurve), ("kcurve-s", run_kcurve_simplified), ("kcurve-t", run_kcurve_trig),
             ("vtracer", run_vtracer)]  # fmt: skip
    if shutil.which("potrace"):
        tools.insert(0, ("potrace", run_potrace))
    else:
        print("potrace not found (apt-get install potrace): its column is missing")
    print(
        f"{'image':22} {'tool':8} {'segs':>5} {'IoU':>6} {'mean px':>8} {'max px':>7} {'ms':>7}   vs potrace"
    )
    met: dict[str, list[str]] = {"kcurve": [], "kcurve-s": [], "kcurve-t": []}
    horse_ms = None
    for path in images:
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        base = None
        for name, fn in tools:
            svg, ms = fn(gray)
            m = measure(svg, gray)
            if name == "potrace":
                base = m
                cmp = ""
            elif base is not None:
                ok = m["segments"] <= base["segments"] and m["mean"] <= base["mean"] + 0.05
                if name in met and not ok:
                    met[name].append(path.stem)
                cmp = (f"segs x{m['segments'] / max(base['segments'], 1):.2f}, "
                       f"mean {m['mean'] - base['mean']:+.3f} px{'' if ok else '  (target missed)'}")  # fmt: skip
            else:
                cmp = ""
            if name == "kcurve" and path.stem == "sk_horse":
                horse_ms = ms
            print(
                f"{path.stem:22} {name:8} {m['segments']:5d} {m['iou']:6.3f} {m['mean']:8.3f} {m['max']:7.2f} {ms:7.1f}   {cmp}"
            )
    if shutil.which("potrace"):
        for name, missed in met.items():
            verdict = "met on every image" if not missed else f"missed on {', '.join(missed)}"
            print(f"target (segments <= potrace, mean <= potrace + 0.05 px), {name}: {verdict}")
    if horse_ms is not None:
        print(f"target (sk_horse within 25 ms, defaults in outline mode): {horse_ms:.0f} ms, "
              f"{'met' if horse_ms <= 25 else 'missed'}")
        horse_threads()
        horse_auto()
        simplify_compiled()


def _alternated(
    runs: int, choices: tuple[Any, ...], choose: Callable[[Any], None], run: Callable[[], str]
) -> tuple[dict[Any, float], dict[Any, str]]:  # fmt: skip
    """``run()`` under each of ``choices`` (set by ``choose``) in turn, ``runs`` rounds: least ms and SVG of each.

    This machine's speed drifts by tens of percent within minutes; alternating and taking the
    least of each is the fair comparison (and the least is what the code costs).
    """
    best = dict.fromkeys(choices, np.inf)
    svg: dict[Any, str] = {}
    for _ in range(runs):
        for choice in choices:
            choose(choice)
            t = time.perf_counter()
            svg[choice] = run()
            best[choice] = min(best[choice], (time.perf_counter() - t) * 1e3)
    return best, svg


def horse_threads(runs: int = 20) -> None:
    """sk_horse with the defaults, its pieces on one thread and on KCURVE_FIT_THREADS, alternated.

    This machine's speed drifts by tens of percent within minutes; alternating the two and
    taking the least of each is the fair comparison (and the least is what the code costs).
    """
    from solver.raster import fit

    gray = cv2.imread(str(SAMPLES / "sk_horse.png"), cv2.IMREAD_GRAYSCALE)
    opts = VectorizeOptions(mode="outline")
    configured = fit.FIT_THREADS
    best, svg = _alternated(runs, (1, configured), lambda threads: setattr(fit, "FIT_THREADS", threads),
                            lambda: vectorize(gray, opts)["svg"])  # fmt: skip
    fit.FIT_THREADS = configured
    same = "the same SVG" if len(set(svg.values())) == 1 else "DIFFERENT SVGs"
    print(f"sk_horse defaults, least of {runs} alternated runs: pieces on 1 thread {best[1]:.1f} ms, "
          f"on {configured} (KCURVE_FIT_THREADS) {best[configured]:.1f} ms ({same}); "
          f"target 25 ms: {'met' if best[configured] <= 25 else 'missed'}")


def horse_auto(runs: int = 10) -> None:
    """sk_horse with every API default (``mode`` auto), next to outline mode, alternated.

    ``auto`` decides per component from its skeleton's width statistics; for a filled shape
    that skeleton (scikit-image's thinning, one pass per pixel of its half-width) is what
    auto costs more than outline, printed as the ``classify`` stage.
    """
    gray = cv2.imread(str(SAMPLES / "sk_horse.png"), cv2.IMREAD_GRAYSCALE)
    best: dict[str, tuple[float, float]] = {"outline": (np.inf, 0.0), "auto": (np.inf, 0.0)}
    svg = {}
    for _ in range(runs):
        for mode in best:
            t = time.perf_counter()
            out = vectorize(gray, VectorizeOptions(mode=mode))
            ms = (time.perf_counter() - t) * 1e3
            svg[mode] = out["svg"]
            if ms < best[mode][0]:
                best[mode] = (ms, float(out["timings"].get("classify", 0.0)))
    same = "the same SVG" if len(set(svg.values())) == 1 else "DIFFERENT SVGs"
    print(f"sk_horse with every API default (mode auto), least of {runs} alternated runs: {best['auto'][0]:.1f} ms "
          f"(classify {best['auto'][1]:.1f} ms), outline mode {best['outline'][0]:.1f} ms ({same}); "
          f"target 25 ms with auto: {'met' if best['auto'][0] <= 25 else 'missed'}")


def simplify_compiled(runs: int = 5) -> None:
    """``simplify`` with its removals and polishes compiled (the default) against the Python code, alternated.

    Both give the same SVG (a test holds them to it bit for bit); the Python code
    (``fit.COMPILED_SIMPLIFY`` off: simplify as it ran before session 28, on the caller's
    thread after each piece's compiled loop) is the baseline, measured in the same run.
    """
    from solver.raster import fit

    print("simplify, least of alternated runs: compiled (default) vs Python code, same process")
    for name in ("sk_horse", "syn_sketch_junctions", "syn_wobbly_loop", "syn_circles"):
        gray = cv2.imread(str(SAMPLES / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
        opts = VectorizeOptions(mode="outline", simplify=True)
        best, svg = _alternated(runs, (True, False), lambda on: setattr(fit, "COMPILED_SIMPLIFY", on),
                                lambda g=gray, o=opts: vectorize(g, o)["svg"])  # fmt: skip
        fit.COMPILED_SIMPLIFY = True
        same = "the same SVG" if svg[True] == svg[False] else "DIFFERENT SVGs"
        print(f"  {name:22} compiled {best[True]:7.1f} ms   Python {best[False]:7.1f} ms   "
              f"x{best[False] / best[True]:.2f} ({same})")


#: The text page's words (cv2 Hershey text): 20 lines of 8 drawn with default_rng(TEXT_SEED).
TEXT_WORDS = ("curve", "kappa", "fit", "bezier", "point", "spline", "vector", "trace", "corner", "smooth",
              "glyph", "outline", "raster", "sketch", "design")  # fmt: skip
TEXT_SEED = 1


def text_image() -> np.ndarray:
    """An 800 × 600 page of small glyphs: 20 lines of cv2.putText (HERSHEY_SIMPLEX 0.6, anti-aliased)."""
    rng = np.random.default_rng(TEXT_SEED)
    img = np.full((600, 800), 255, np.uint8)
    for i in range(20):
        line = " ".join(str(w) for w in rng.choice(TEXT_WORDS, 8))
        cv2.putText(img, line, (10, 25 + i * 29), cv2.FONT_HERSHEY_SIMPLEX, 0.6, 0, 1, cv2.LINE_AA)
    return img


def text_page(runs: int = 3) -> None:
    """A page of ~1,200 glyph outlines: kcurve (defaults, outline mode) next to potrace.

    Where kcurve is furthest from potrace's speed: each outline costs a few hundred µs of
    Python (detection, the pieces' preparation and settling, the JSON) around compiled loops
    of ~10–150 µs. The baseline in the same process: every piece handed to the fit threads
    (``fit.THREAD_MIN_SAMPLES`` 0, the code before session 39), alternated with the default.
    """
    from solver.raster import fit

    gray = text_image()
    opts = VectorizeOptions(mode="outline")
    bound = fit.THREAD_MIN_SAMPLES
    paths = len(vectorize(gray, opts)["paths"])
    best, svg = _alternated(runs, (bound, 0), lambda b: setattr(fit, "THREAD_MIN_SAMPLES", b),
                            lambda: vectorize(gray, opts)["svg"])  # fmt: skip
    fit.THREAD_MIN_SAMPLES = bound
    same = "the same SVG" if len(set(svg.values())) == 1 else "DIFFERENT SVGs"
    m = measure(svg[bound], gray)
    print(f"\ntext page (800 × 600, 20 lines of Hershey text, {paths} outlines), least of {runs} alternated runs:")
    print(f"  kcurve   {m['segments']:6d} segs, IoU {m['iou']:.3f}, mean {m['mean']:.3f} px, "
          f"{best[bound]:7.0f} ms ({best[bound] * 1e3 / max(paths, 1):.0f} µs per outline); every piece on the "
          f"fit threads {best[0]:.0f} ms (x{best[0] / best[bound]:.2f}, {same})")  # fmt: skip
    if shutil.which("potrace"):
        ptxt, pms = run_potrace(gray)
        pm = measure(ptxt, gray)
        print(f"  potrace  {pm['segments']:6d} segs, IoU {pm['iou']:.3f}, mean {pm['mean']:.3f} px, {pms:7.0f} ms "
              f"(kcurve x{best[bound] / pms:.0f} its time)")
    thin_ink_rules(gray)


def thin_ink_rules(gray: np.ndarray) -> None:
    """The text page, anti-aliased and thresholded to two levels: the thin-ink rules on and off.

    On: the defaults (a path's tolerance at most ``width_tolerance`` × its width, the outline
    trace smoothed by at most ``pipeline.TRACE_SMOOTHING_WIDTH`` × it). Off, the baseline (the
    code before session 40): ``width_tolerance`` 0 and the trace smoothed as thick ink is. And
    the trace itself (its polygon, unfitted), measured the same way. One run each.
    """
    from solver.raster import pipeline

    binary = np.where(gray < 128, 0, 255).astype(np.uint8)
    for name, img in (("anti-aliased", gray), ("two-level", binary)):
        print(f"  {name} page, thin-ink rules on (the defaults) / off (width_tolerance 0, thick-ink smoothing):")
        for label, tsw, wt in (("on", pipeline.TRACE_SMOOTHING_WIDTH, VectorizeOptions().width_tolerance),
                               ("off", np.inf, 0.0)):  # fmt: skip
            saved = pipeline.TRACE_SMOOTHING_WIDTH
            pipeline.TRACE_SMOOTHING_WIDTH = tsw
            try:
                opts = VectorizeOptions(mode="outline", width_tolerance=wt)
                t = time.perf_counter()
                svg = vectorize(img, opts)["svg"]
                ms = (time.perf_counter() - t) * 1e3
                comps, found = pipeline.traces(img, opts)
            finally:
                pipeline.TRACE_SMOOTHING_WIDTH = saved
            m = measure(svg, img)
            rings = " ".join("M" + " L".join(f"{x:.4f},{y:.4f}" for x, y in tr.points) + " Z" for tr in found)
            tm = measure(f'<svg><path d="{rings}"/></svg>', img)
            print(f"    {label:3}  kcurve {m['segments']:6d} segs, IoU {m['iou']:.3f}, mean {m['mean']:.3f} px, "
                  f"{ms:5.0f} ms; the trace itself IoU {tm['iou']:.3f}, mean {tm['mean']:.3f} px")  # fmt: skip


#: Held-out synthetic sketches the outline totals run on (the first of HELD_OUT).
SYNTHETIC_OUTLINES = 60


def synthetic_outlines() -> None:
    """Outline mode on held-out synthetic sketches: every tool's total segments and mean of means.

    Wider than the five samples (random κ and εκ shapes with corners, strokes, blocky glyphs,
    rendered with tremor, blur, noise and JPEG artefacts: ``scripts/synthetic.py``); one run
    of each tool per image, measured as the table measures.
    """
    sys.path.insert(0, str(ROOT / "scripts"))
    import synthetic

    tools: list[tuple[str, Callable[[np.ndarray], str]]] = [
        ("kcurve", lambda g: vectorize(g, VectorizeOptions(mode="outline"))["svg"]),
        ("kcurve-s", lambda g: vectorize(g, VectorizeOptions(mode="outline", simplify=True))["svg"]),
        ("vtracer", lambda g: _vtracer_of(g)()),
    ]
    if shutil.which("potrace"):
        tools.insert(0, ("potrace", lambda g: run_potrace_once(g)))
    seeds = HELD_OUT[:SYNTHETIC_OUTLINES]
    totals = {name: [0, 0.0, 0.0] for name, _ in tools}  # segments, sum of means, seconds
    for seed in seeds:
        gray = synthetic.make(seed).image
        for name, fn in tools:
            t = time.perf_counter()
            svg = fn(gray)
            totals[name][2] += time.perf_counter() - t
            m = measure(svg, gray)
            totals[name][0] += m["segments"]
            totals[name][1] += m["mean"]
    print(f"\noutline mode on {len(seeds)} held-out synthetic sketches (seeds {seeds.start}..{seeds.stop - 1}), "
          "totals: segments, mean of the mean boundary px, s")  # fmt: skip
    base = totals.get("potrace")
    for name, (segs, means, secs) in totals.items():
        cmp = ""
        if base is not None and name != "potrace":
            cmp = (f"   segs x{segs / max(base[0], 1):.2f}, mean {(means - base[1]) / len(seeds):+.3f} px"
                   f" (the samples' target would be {'met' if segs <= base[0] and means <= base[1] + 0.05 * len(seeds) else 'missed'})")  # fmt: skip
        print(f"  {name:8} {segs:6d} {means / len(seeds):7.3f} {secs:6.1f}{cmp}")


def run_potrace_once(gray: np.ndarray) -> str:
    """The SVG potrace makes of one image, one run (:func:`run_potrace` without its timing)."""
    with tempfile.TemporaryDirectory() as tmp:
        return _potrace_in(tmp, gray)()


def main() -> None:
    """Outline table, the text page, synthetic outline totals, centrelines, salient-point F1."""
    _outline_table()
    text_page()
    synthetic_outlines()
    centerlines()
    salient_f1()


if __name__ == "__main__":
    main()
