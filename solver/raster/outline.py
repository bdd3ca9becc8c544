"""Outlines: ``cv2.findContours`` with hierarchy, then a sub-pixel boundary.

Each contour of the ink mask (8-connected ink, outer boundaries and holes from the
two-level hierarchy) is a chain of boundary pixel centres. It is moved to the sub-pixel
boundary by searching, along the chain's normal, for the crossing of the threshold level
in the bilinearly interpolated gray image (for a binary image that is the pixel edge; for
anti-aliased ink the true edge to a fraction of a pixel), then resampled at uniform
spacing and smoothed at a small Gaussian scale that removes the staircase of binary input.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
from numba import njit

from solver.points import FloatArray
from solver.raster import polyline
from solver.raster.binarize import Gray, Mask

#: Sample spacing of traced outlines, px.
SPACING = 0.5
#: How far along the normal the sub-pixel search looks, px.
SEARCH = 1.5


@dataclass(slots=True)
class Contour:
    """A closed traced boundary: ``hole`` for inner boundaries; ``parent`` its outer one."""

    points: FloatArray
    hole: bool
    parent: int
    label: int  # the ink component (outer boundary index) it belongs to
    sigma: float = 0.0  # the Gaussian smoothing along it, px
    blur: float = math.nan  # its ink edge's blur σ, px (:func:`edge_blur`; NaN: not measured)


def find(mask: Mask) -> tuple[list[FloatArray], list[bool], list[int]]:
    """Pixel-centre chains, hole flags and parent indices (``cv2.RETR_CCOMP``)."""
    padded = np.pad(mask, 1).astype(np.uint8)
    found, hierarchy = cv2.findContours(padded, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    chains: list[FloatArray] = []
    holes: list[bool] = []
    parents: list[int] = []
    if hierarchy is None:
        return chains, holes, parents
    for c, h in zip(found, hierarchy[0], strict=True):
        chains.append(c[:, 0, :].astype(np.float64) - 1.0 + 0.5)
        holes.append(bool(h[3] >= 0))
        parents.append(int(h[3]))
    return chains, holes, parents


def gray_at(gray: npt.NDArray[np.float32], pts: FloatArray) -> FloatArray:
    """Bilinear gray values at image points (pixel centres at half-integers; cv2.remap)."""
    flat = pts.reshape(-1, 2).astype(np.float32) - np.float32(0.5)
    n = len(flat)
    cols = 1024
    rows = -(-n // cols)
    pad = np.zeros((rows * cols - n, 2), np.float32)
    full = np.vstack([flat, pad])
    mx = np.ascontiguousarray(full[:, 0]).reshape(rows, cols)
    my = np.ascontiguousarray(full[:, 1]).reshape(rows, cols)
    vals = cv2.remap(gray, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.asarray(vals, dtype=np.float64).ravel()[:n].reshape(pts.shape[:-1])


def subpixel(
    chain: FloatArray, grayf: npt.NDArray[np.float32], level: float, closed: bool, hole: bool = False
) -> FloatArray:  # fmt: skip
    """Move each point along its normal to the nearest crossing of ``level`` from ink to ground (if any).

    ``chain`` is a boundary of ink (gray below ``level``) as :func:`find` gives it, ``hole``
    whether it is a hole's: the crossing taken is where the gray, followed from the ink
    towards the ground, rises through ``level``. Of a stroke a pixel or two thick the other
    side's edge is about as near as its own (the boundary pixel's centre lies mid-stroke), and
    the nearest crossing either way had put both sides of the stroke on one edge (glyphs'
    hairlines pinched to nothing).
    """
    if len(chain) < 3:
        return chain
    d1 = polyline.first_derivative(chain, closed, 2.0)
    norm = np.hypot(d1[:, 0], d1[:, 1])[:, None]
    normal = np.column_stack([-d1[:, 1], d1[:, 0]]) / np.maximum(norm, 1e-12)
    steps = np.linspace(-SEARCH, SEARCH, int(round(2 * SEARCH / 0.1)) + 1)
    mx, my = _probe_maps(chain, normal, steps, REMAP_COLS)
    vals = cv2.remap(grayf, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return _to_crossings(chain, normal, vals, level, steps, 0.5 * (steps[1:] + steps[:-1]), _outward(chain, hole))


def _outward(chain: FloatArray, hole: bool) -> float:
    """+1 where ``chain``'s normals (−y′, x′) point from its ink to the ground, −1 where they point into the ink.

    ``cv2.findContours`` runs outer boundaries one way round and holes the other, so that
    the ink is on one side of both (their shoelace areas are negative and positive in image
    coordinates); a chain with the other orientation has its normals into the ink.
    """
    x, y = chain[:, 0], chain[:, 1]
    area = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    return -1.0 if (hole and area < 0.0) or (not hole and area > 0.0) else 1.0


#: Row length of the coordinate maps handed to ``cv2.remap`` (its maps are 2-D images).
REMAP_COLS = 1024


@njit(cache=True, error_model="numpy")
def _probe_maps(chain: FloatArray, normal: FloatArray, steps: FloatArray, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """``cv2.remap``'s maps of the probes ``chain[j] + steps[i] · normal[j]``, as :func:`gray_at` lays them out.

    Probe (j, i) is entry j · len(steps) + i of the flattened maps (rows of ``cols``, the
    tail zero), in float32 and shifted by half a pixel (pixel centres at half-integers), from
    the same float64 probes numpy's broadcast made: without the (points × probes × 2)
    temporaries, whose inner loop ran two values at a time (1.2 ms for the horse's outline).
    """
    n, count = chain.shape[0], steps.shape[0]
    total = n * count
    rows = -(-total // cols)
    mx = np.zeros((rows, cols), dtype=np.float32)
    my = np.zeros((rows, cols), dtype=np.float32)
    half = np.float32(0.5)
    for j in range(n):
        for i in range(count):
            q = j * count + i
            x = chain[j, 0] + steps[i] * normal[j, 0]
            y = chain[j, 1] + steps[i] * normal[j, 1]
            mx[q // cols, q % cols] = np.float32(x) - half
            my[q // cols, q % cols] = np.float32(y) - half
    return mx, my


@njit(cache=True, error_model="numpy")
def _to_crossings(
    chain: FloatArray, normal: FloatArray, vals: np.ndarray, level: float, steps: FloatArray, mid: FloatArray,
    outward: float = 1.0,
) -> FloatArray:  # fmt: skip
    """Each chain point moved along its normal to the nearest rise of gray − ``level`` through 0 towards the ground.

    ``vals`` are the remapped gray values of the probes (:func:`_probe_maps`' layout); between
    probes the crossing is interpolated linearly. ``outward`` (±1): the normals' direction
    from ink to ground (:func:`_outward`); only a change from negative (ink) to non-negative
    in that direction counts. A point without one stays. Of two equally near changes the
    first, on the negative side (as numpy's ``argmin`` took it in the whole-array form this
    replaced).
    """
    n, count = chain.shape[0], steps.shape[0]
    cols = vals.shape[1]
    out = np.empty((n, 2))
    pitch = steps[1] - steps[0]
    v = np.empty(count)
    for j in range(n):
        for i in range(count):
            q = j * count + i
            v[i] = np.float64(vals[q // cols, q % cols]) - level
        k = 0
        best = np.inf
        for i in range(count - 1):
            # np.signbit: the sign bit (-0.0 counts as negative)
            below, after = math.copysign(1.0, v[i]) < 0.0, math.copysign(1.0, v[i + 1]) < 0.0
            if below != after and below == (outward > 0.0):
                a = abs(mid[i])
                if a < best:
                    best, k = a, i
        s = 0.0
        if np.isfinite(best):
            v0, v1 = v[k], v[k + 1]
            frac = v0 / (v0 - v1 if v0 != v1 else 1.0)
            s = steps[k] + frac * pitch
        out[j, 0] = chain[j, 0] + s * normal[j, 0]
        out[j, 1] = chain[j, 1] + s * normal[j, 1]
    return out


#: :func:`edge_blur`: the gray's slope across a boundary by centred differences ±EDGE_PROBE px
#: along its normal, at every EDGE_EVERY-th sample.
EDGE_PROBE = 0.25
EDGE_EVERY = 4
#: :func:`edge_blur`'s largest answer, px (a boundary along which the gray hardly rises).
EDGE_BLUR_MAX = 4.0


@njit(cache=True)
def _edge_probes(p: FloatArray, probe: float) -> FloatArray:
    """The points ``probe`` px either side of each of the closed polyline ``p`` along its normal (all +, then all −).

    The normal of point i is that of the chord from i − 1 to i + 1, (−dy, dx) / max(|d|, 1e-12),
    number for number as numpy's roll, hypot and broadcast give it (compiled: numpy's small-array
    calls cost ~20 µs an outline, ~25 ms on the bench's page of 1,200 glyphs).
    """
    m = p.shape[0]
    out = np.empty((2 * m, 2))
    for i in range(m):
        a, b = p[(i + 1) % m], p[(i - 1) % m]
        dx, dy = a[0] - b[0], a[1] - b[1]
        den = max(math.hypot(dx, dy), 1e-12)
        nx, ny = -dy / den, dx / den
        out[i, 0], out[i, 1] = p[i, 0] + probe * nx, p[i, 1] + probe * ny
        out[m + i, 0], out[m + i, 1] = p[i, 0] - probe * nx, p[i, 1] - probe * ny
    return out


@njit(cache=True)
def _half_median_gap(vals: FloatArray) -> float:
    """The median of |vals[i] − vals[m + i]| over the two halves of ``vals`` (m each), as np.median gives it."""
    m = vals.shape[0] // 2
    gaps = np.empty(m)
    for i in range(m):
        gaps[i] = abs(vals[i] - vals[m + i])
    return float(np.median(gaps))


def edge_blur(grayf: npt.NDArray[np.float32], pts: FloatArray, contrast: float) -> float:
    """The Gaussian blur σ (px) of the ink's edge along the closed trace ``pts``.

    A step of contrast C blurred by σ rises at C / (σ √(2π)) where it crosses its middle, which
    is where the trace runs: the median of the gray's slope across the trace gives σ. On sharp
    ink it is the pixels' own spread, ~0.5 px anti-aliased (0.43 two-level); blurred by a
    Gaussian of 0.5 / 1 / 1.5 px, 0.64 / 1.12 / 1.58 (80 × 50 px rectangles).
    """
    p = np.ascontiguousarray(pts[::EDGE_EVERY])
    if len(p) < 3 or not contrast > 0.0:
        return math.nan
    vals = gray_at(grayf, _edge_probes(p, EDGE_PROBE))
    slope = _half_median_gap(vals) / (2.0 * EDGE_PROBE)
    if not slope > 0.0:
        return EDGE_BLUR_MAX
    return min(contrast / (math.sqrt(2.0 * math.pi) * slope), EDGE_BLUR_MAX)


def trace(
    mask: Mask, gray: Gray, edge: float, smoothing_px: float | Callable[[FloatArray], float] = 0.8,
    limit: int | None = None, contrast: float | None = None,
) -> list[Contour]:
    """Every closed boundary of ``mask`` at sub-pixel accuracy, outer ones first per component.

    ``smoothing_px``: the Gaussian's σ in px, or a function of a boundary's pixel-centre
    chain (``cv2.findContours``' points, on its ink pixels) that gives it per boundary.
    ``limit``: ValueError when there are more boundaries (outer ones and holes) than this,
    found before any is refined (a 1-px checkerboard has a hole per white cell).
    ``contrast`` (bare ground − solid ink): each boundary's edge blur is measured
    (:func:`edge_blur`, ``Contour.blur``); None: not.
    """
    chains, holes, parents = find(mask)
    if limit is not None and len(chains) > limit:
        raise ValueError(f"the image has {len(chains)} outlines (outer boundaries and holes); the limit is {limit}")
    grayf = gray.astype(np.float32)
    out: list[Contour] = []
    for i, chain in enumerate(chains):
        pts = subpixel(chain, grayf, edge, True, holes[i])
        pts = polyline.resample(pts, True, SPACING)
        sigma = smoothing_px(chain) if callable(smoothing_px) else smoothing_px
        pts = polyline.smooth(pts, True, sigma / SPACING)
        label = parents[i] if holes[i] else i
        blur = math.nan if contrast is None else edge_blur(grayf, pts, contrast)
        out.append(Contour(points=pts, hole=holes[i], parent=parents[i], label=label, sigma=sigma, blur=blur))
    return out
