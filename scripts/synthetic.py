"""Synthetic sketches with known salient points, for training and for held-out evaluation.

A sketch is a closed κ-curve or εκ-curve (random a) through 4–9 random points around a
centre, some of them corners (one sketch in five: all, a polygon), filled or (two in five)
stroked with a random width, rendered at 4x and reduced (anti-aliased), then degraded:
boundary tremor (a smooth random normal offset), blur, gray noise and JPEG artefacts.

One sketch in seven (drawn from a stream of its own, so that the others are the same
sketches as before there were blocky ones) is instead a blocky glyph: the outline of a
connected union of grid cells 4–30 px wide and high (1–6 of them across and down), the
shapes of block letters, bars with square ends and small rectangles, axis-aligned or turned,
filled and degraded alike; its truth is every vertex, a corner (90°, convex or concave).

Ground truth: the corners, and the curvature maxima, i.e. the curve's own input points
(a κ-family curve has its |κ| maxima exactly there). A maximum counts only if it is one a
viewer can see and place: |κ| at least 1/40 px⁻¹, at least twice the smallest |κ| on either
side before the neighbouring points, and falling to 85% of the peak within 6 px of arc on
both sides (a broad maximum has no position to within 3 px); a corner only if it turns by
35° or more; weaker ones
are ``ignore`` points (a detection near them is neither right nor wrong). Everything is drawn from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

import solver

SIZE = 256
SUPER = 4
#: Share of sketches drawn as strokes of random width (2.5–10 px) rather than filled.
STROKES = 0.4


@dataclass(slots=True)
class Sketch:
    """An 8-bit gray image and its ground truth, in pixel-edge image coordinates."""

    image: np.ndarray
    mode: str  # "outline" (a filled shape) or "centerline" (a stroke: the truth is its centreline)
    corners: np.ndarray  # (k, 2)
    maxima: np.ndarray  # (m, 2)
    ignore: np.ndarray  # (j, 2)
    kind: str = "curve"  # or "blocky" (see the module docstring)


def _curve(rng: np.random.Generator) -> tuple[solver.Curve, np.ndarray, np.ndarray]:
    n = int(rng.integers(4, 10))
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    # keep the points apart
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(-0.35, 0.35, n) * (2 * np.pi / n)
    ang += rng.uniform(0, 2 * np.pi)
    # alternate outer and inner points (lobes and waists), so that maxima are pronounced
    rad = np.where(np.arange(n) % 2 == 0, rng.uniform(70, 110, n), rng.uniform(35, 80, n))
    pts = np.column_stack([SIZE / 2 + rad * np.cos(ang), SIZE / 2 + rad * np.sin(ang)])
    # one sketch in five is a polygon (every point a corner, straight sides), the rest mix
    corners = rng.random(n) < (1.0 if rng.random() < 0.2 else 0.3)
    family = "epsilon" if rng.random() < 0.4 else "kappa"
    kw = {"a": float(rng.uniform(2 / 3, 0.9))} if family == "epsilon" else {}
    curve = solver.fit(pts, closed=True, family=family, corners=corners.tolist(), **kw)
    return curve, pts, corners


def _visible_maxima(curve: solver.Curve, pts: np.ndarray, corners: np.ndarray) -> tuple[list[int], list[int]]:
    m = len(curve.controls)
    u = np.linspace(0, m, 400 * m, endpoint=False)
    k = np.abs(curve.curvature(u))
    xy = curve.evaluate(u)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(np.vstack([xy, xy[:1]]), axis=0).T))])
    n = len(pts)
    near = [int(np.argmin(np.hypot(*(xy - p).T))) for p in pts]
    good, weak = [], []
    for i in range(n):
        if corners[i]:
            j = near[i]
            before = xy[j] - xy[(j - 80) % len(u)]
            after = xy[(j + 80) % len(u)] - xy[j]
            turn = abs(np.arctan2(before[0] * after[1] - before[1] * after[0], float(before @ after)))
            if turn < np.radians(35.0):
                weak.append(i)  # a corner too blunt to see
            continue
        j = near[i]
        a, b = near[(i - 1) % n], near[(i + 1) % n]
        left = k[np.arange(a, j + (len(u) if j < a else 0)) % len(u)] if a != j else k[[j]]
        right = k[np.arange(j, b + (len(u) if b < j else 0)) % len(u)] if b != j else k[[j]]
        peak = float(k[j])
        # localisable: |κ| falls to 85% of the peak within 6 px of arc on both sides
        ahead = (arc[:-1] - arc[j]) % arc[-1]
        behind = (arc[j] - arc[:-1]) % arc[-1]
        at6 = [k[(off > 5.0) & (off < 7.0)] for off in (ahead, behind)]
        sharp = all(len(v) and float(v.max()) <= 0.85 * peak for v in at6)
        if peak >= 1 / 40 and sharp and peak >= 2 * float(left.min()) and peak >= 2 * float(right.min()):
            good.append(i)
        else:
            weak.append(i)
    return good, weak


def _degrade(big: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The SUPER× drawing reduced (anti-aliased), blurred, noisy and JPEG-compressed, at random."""
    img = cv2.resize(big, (SIZE, SIZE), interpolation=cv2.INTER_AREA)
    sigma = rng.uniform(0.0, 1.0)
    if sigma > 0.2:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    noise = rng.normal(0, rng.uniform(0, 8), img.shape)
    img = np.clip(img.astype(float) + noise, 0, 255).astype(np.uint8)
    quality = int(rng.integers(40, 96))
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)


def _cells(rng: np.random.Generator) -> np.ndarray:
    """A random connected union of grid cells without holes or pinches (bool, padded by one cell)."""
    rows, cols = (int(v) for v in rng.integers(1, 7, 2))
    while True:
        grid = np.zeros((rows + 2, cols + 2), np.uint8)
        grid[1:-1, 1:-1] = rng.random((rows, cols)) < 0.75
        count, labels = cv2.connectedComponents(grid, connectivity=4)
        if count < 2:
            continue
        sizes = np.bincount(labels.ravel())[1:]
        cells = labels == 1 + int(np.argmax(sizes))
        # two cells touching at a vertex only (a pinch): fill one of the other two
        for r in range(cells.shape[0] - 1):
            for c in range(cells.shape[1] - 1):
                q = cells[r : r + 2, c : c + 2]
                if q[0, 0] == q[1, 1] and q[0, 1] == q[1, 0] and q[0, 0] != q[0, 1]:
                    q[0, 1] = q[1, 0] = True
        # holes: every empty cell not reachable from the border is filled
        outside = cv2.floodFill((~cells).astype(np.uint8), None, (0, 0), 2)[1] == 2
        return ~outside


def _rectilinear(cells: np.ndarray) -> np.ndarray:
    """The vertices (grid units, x right, y down) of the outline of ``cells``, in order."""
    k = 8  # each cell drawn k × k: the traced contour's corners round to grid vertices
    big = np.kron(cells.astype(np.uint8), np.ones((k, k), np.uint8))
    contours, _ = cv2.findContours(big, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    raw = contours[0].reshape(-1, 2).astype(float)
    # a contour point is a boundary pixel's centre: its grid vertex is the nearest one
    vert = np.round((raw + 0.5) / k)
    keep = []
    for i in range(len(vert)):
        a, b, c = vert[i - 1], vert[i], vert[(i + 1) % len(vert)]
        if np.array_equal(a, b):
            continue
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if cross != 0.0 or np.array_equal(b, c):
            keep.append(b)
    out = [v for i, v in enumerate(keep) if not np.array_equal(v, keep[i - 1])]
    return np.array(out)


def _blocky(rng: np.random.Generator) -> Sketch:
    """A blocky glyph (see the module docstring): its outline filled, its vertices the truth."""
    cells = _cells(rng)
    vert = _rectilinear(cells) - 1.0  # without the padding cell
    cw, ch = rng.uniform(4.0, 30.0, 2)
    xy = vert * [cw, ch]
    xy -= xy.mean(axis=0)
    angle = 0.0 if rng.random() < 0.5 else rng.uniform(0.0, np.pi)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    xy = xy @ rot.T + SIZE / 2 + rng.uniform(-30.0, 30.0, 2)
    big = np.full((SIZE * SUPER, SIZE * SUPER), 255, np.uint8)
    fine = [np.round((xy * SUPER - 0.5) * 16).astype(np.int32)]
    cv2.fillPoly(big, fine, 0, cv2.LINE_AA, shift=4)
    img = _degrade(big, rng)
    none = np.zeros((0, 2))
    return Sketch(image=img, mode="outline", corners=xy, maxima=none, ignore=none, kind="blocky")


#: Share of sketches that are blocky glyphs (see the module docstring).
BLOCKY = 1 / 7


def make(seed: int) -> Sketch:
    """One sketch from ``seed`` (reproducible)."""
    if np.random.default_rng([seed, 2]).random() < BLOCKY:
        return _blocky(np.random.default_rng([seed, 3]))
    rng = np.random.default_rng(seed)
    while True:
        try:
            curve, pts, corners = _curve(rng)
        except solver.SolverError:
            continue
        if curve.diagnostics.converged:
            break
    m = len(curve.controls)
    u = np.linspace(0, m, 60 * m, endpoint=False)
    poly = curve.evaluate(u)
    # tremor: smooth random offset along the normal
    d = np.gradient(poly, axis=0)
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / np.maximum(np.hypot(*d.T), 1e-12)[:, None]
    amp = rng.uniform(0.0, 0.6)
    freq = rng.integers(3, 12)
    phase = rng.uniform(0, 2 * np.pi, 2)
    s = np.linspace(0, 2 * np.pi, len(poly), endpoint=False)
    wobble = amp * (np.sin(freq * s + phase[0]) + 0.5 * np.sin(2.3 * freq * s + phase[1])) / 1.5
    poly = poly + wobble[:, None] * normal
    big = np.full((SIZE * SUPER, SIZE * SUPER), 255, np.uint8)
    # pixel-edge coordinates: fine pixel index i spans [i, i + 1] / SUPER; cv2 draws with centres at integers
    fine = [np.round((poly * SUPER - 0.5) * 16).astype(np.int32)]
    stroke = rng.random() < STROKES
    if stroke:
        width = rng.uniform(2.5, 10.0)
        cv2.polylines(big, fine, True, 0, max(1, int(round(width * SUPER))), cv2.LINE_AA, shift=4)
    else:
        cv2.fillPoly(big, fine, 0, cv2.LINE_AA, shift=4)
    img = _degrade(big, rng)
    good, weak = _visible_maxima(curve, pts, corners)
    sharp = corners.copy()
    sharp[weak] = False
    mode = "centerline" if stroke else "outline"
    return Sketch(image=img, mode=mode, corners=pts[sharp], maxima=pts[good], ignore=pts[weak])


#: Detections this close (px) to an ``ignore`` point are not judged: ignored maxima are the
#: broad ones, whose position is not defined to within 3 px (see the sharpness test).
IGNORE_RADIUS = 8.0


def detected(sketch: Sketch, detector: str) -> tuple[np.ndarray, int]:
    """Salient points the vectorizer's detector finds in ``sketch`` (in its mode), and trace samples."""
    pts, _, samples = detected_kinds(sketch, detector)
    return pts, samples


def detected_kinds(sketch: Sketch, detector: str) -> tuple[np.ndarray, list[str], int]:
    """:func:`detected` with each point's kind (``corner``, ``curvature-max``)."""
    from solver.raster.fit import corner_positions
    from solver.raster.outline import SPACING
    from solver.raster.pipeline import VectorizeOptions, detect, traces

    opts = VectorizeOptions(mode=sketch.mode, detector=detector)
    _, found = traces(sketch.image, opts)
    pts = []
    kinds: list[str] = []
    for tr in found:
        sal = detect(tr.points, tr.closed, tr.width, opts, tr.reach)
        kinds.extend(sal.kind)
        zone = max(2, int(round(tr.reach / SPACING)))
        # corners where the vectorizer puts them: where their sides meet, each side short of
        # the next corner (as fit_polyline does)
        where = tr.points[sal.index].copy()
        at = [q for q, k in enumerate(sal.kind) if k == "corner"]
        if at:
            where[at] = corner_positions(tr.points, [int(sal.index[q]) for q in at], tr.closed, zone, 3 * zone,
                                         max(2.5, tr.reach))  # fmt: skip
        pts.extend(where)
    return (np.vstack(pts) if pts else np.zeros((0, 2))), kinds, sum(len(tr.points) for tr in found)


def f1(found: np.ndarray, sketch: Sketch, radius: float = 3.0) -> tuple[int, int, int]:
    """True positives, false positives, false negatives at ``radius`` (greedy nearest matching).

    Unmatched detections within ``IGNORE_RADIUS`` of an ``ignore`` point are not counted.
    """
    truth = np.vstack([sketch.corners.reshape(-1, 2), sketch.maxima.reshape(-1, 2)])
    used = np.zeros(len(truth), bool)
    matched = np.zeros(len(found), bool)
    for i, j in _matches(found, truth, radius):
        matched[i] = used[j] = True
    tp = int(matched.sum())
    fp = 0
    for i, f in enumerate(found):
        if matched[i]:
            continue
        if len(sketch.ignore) and np.hypot(*(sketch.ignore - f).T).min() <= IGNORE_RADIUS:
            continue
        fp += 1
    return tp, fp, int((~used).sum())


def _matches(found: np.ndarray, truth: np.ndarray, radius: float) -> list[tuple[int, int]]:
    """Greedy nearest matching within ``radius``: (detection, truth) index pairs."""
    pairs = sorted(
        ((float(np.hypot(*(f - t))), i, j) for i, f in enumerate(found) for j, t in enumerate(truth)),
    )
    taken_f: set[int] = set()
    taken_t: set[int] = set()
    out = []
    for dist, i, j in pairs:
        if dist > radius or i in taken_f or j in taken_t:
            continue
        taken_f.add(i)
        taken_t.add(j)
        out.append((i, j))
    return out


def kind_counts(found: np.ndarray, kinds: list[str], sketch: Sketch, radius: float = 3.0) -> tuple[int, int, int, int]:
    """Of the matched true corners and maxima (as :func:`f1` matches), how many got their own kind.

    Returns (corners found as corners, corners found, maxima found as curvature maxima, maxima
    found): F1 counts positions only, and a maximum taken for a corner breaks the curve's
    tangent there.
    """
    corners = len(sketch.corners.reshape(-1, 2))
    truth = np.vstack([sketch.corners.reshape(-1, 2), sketch.maxima.reshape(-1, 2)])
    cc = cn = mm = mn = 0
    for i, j in _matches(found, truth, radius):
        if j < corners:
            cn += 1
            cc += kinds[i] == "corner"
        else:
            mn += 1
            mm += kinds[i] != "corner"
    return cc, cn, mm, mn
