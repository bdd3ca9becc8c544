"""Gray image to ink mask: threshold (Otsu or given), speckle removal, stroke width.

Conventions (as everywhere in :mod:`solver.raster`): ink is dark on a light ground; pixel
(row r, column c) spans [c, c + 1] × [r, r + 1] in image coordinates (x right, y down), so
its centre is (c + 0.5, r + 0.5).
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

Gray = npt.NDArray[np.uint8]
Mask = npt.NDArray[np.bool_]


def ink_threshold(gray: Gray, threshold: int | None) -> int:
    """The level T with ink = gray < T: the given one, or Otsu's (cv2) when None."""
    if threshold is not None:
        return int(threshold)
    lo, hi = int(gray.min()), int(gray.max())
    if lo == hi:
        return 128
    otsu, _ = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY_INV | cv2.THRESH_OTSU)
    return int(otsu) + 1  # cv2 marks ink where gray <= otsu


#: :func:`edge_level`'s solid ink and bare ground: these quantiles of the ink's and the ground's gray.
SOLID_INK, BARE_GROUND = 0.05, 0.95


def edge_level(gray: Gray, level: int) -> float:
    """The gray level of the ink edge: halfway between solid ink and bare ground.

    Solid ink is the SOLID_INK quantile of the ink pixels' gray (gray < ``level``), bare
    ground the BARE_GROUND quantile of the others' (from the image's histogram): anti-aliased
    ink covers half a pixel where its gray is halfway between the two. For binary input (0 and
    255, where Otsu's threshold sits next to the ink value) it is the pixel edge, not the ink
    pixel. Until session 41 it was halfway between the mean ink and mean ground gray, which
    the partly covered pixels of thin ink pull towards the ground (the bench's page of 2.3 px
    Hershey glyphs: 150.6, where its pixels are half covered at ~127.5; the traced outlines
    passed ~0.1 px outside).
    """
    return edge_and_contrast(gray, level)[0]


def edge_and_contrast(gray: Gray, level: int) -> tuple[float, float]:
    """:func:`edge_level` and the ink's contrast, bare ground − solid ink (0 where either is missing)."""
    hist = np.bincount(np.asarray(gray, dtype=np.uint8).ravel(), minlength=256).astype(np.int64)
    cut = min(max(int(level), 0), 256)
    ink, ground = hist[:cut], hist[cut:]
    if not ink.sum() or not ground.sum():
        return level - 0.5, 0.0
    solid = _quantile(ink, SOLID_INK)
    bare = cut + _quantile(ground, BARE_GROUND)
    return 0.5 * (solid + bare), float(bare - solid)


def mean_edge_level(gray: Gray, level: int) -> float:
    """Halfway between the mean ink and the mean ground gray: :func:`edge_level` until session 41.

    Centrelines still centre each stroke between its edges at this level (their width is
    measured there): with :func:`edge_level` one round of the wobbly loop sample's centreline
    fit met a κ solve that ran to its iteration limit (36 → 97 ms) and the junction sketch's
    centrelines came out with 11 segments instead of 12; the change was made and measured for
    outlines.
    """
    ink = gray < level
    if not ink.any() or ink.all():
        return level - 0.5
    return 0.5 * (float(gray[ink].mean()) + float(gray[~ink].mean()))


def _quantile(hist: npt.NDArray[np.int64], q: float) -> float:
    """The least gray whose cumulative count reaches ``q`` of the histogram's (its first bin is gray 0)."""
    cum = np.cumsum(hist)
    return float(np.searchsorted(cum, q * cum[-1], side="left"))


#: :func:`flatten`'s ground estimate: a closing by a square FLATTEN_FRACTION × the image's
#: longer side (at least FLATTEN_LEAST px), then a box blur of that size.
FLATTEN_FRACTION = 1.0 / 16.0
FLATTEN_LEAST = 15


def flatten(gray: Gray) -> Gray:
    """Dark ink on a ground of uneven brightness (a photographed page), the ground made even.

    The ground's brightness is estimated everywhere by a grayscale closing (each pixel the
    least of the largest values around it) with a square FLATTEN_FRACTION × the image's longer
    side, which takes away dark ink narrower than the square, then smoothed by a box blur of
    that size; the image is divided by it (255 × gray / ground, clipped to 0–255): the ground
    comes out near white everywhere and ink keeps its contrast to the ground near it, so that
    one threshold (Otsu's, or the one given) separates them across the image. Ink wider than
    the square (a filled shape) stays in the estimate and is divided by itself: a gray fill
    turns white, solid black stays black with its anti-aliased edge lightened. For line art,
    text and sketches.
    """
    h, w = gray.shape
    size = max(FLATTEN_LEAST, int(round(FLATTEN_FRACTION * max(h, w)))) | 1
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (size, size))
    ground = cv2.morphologyEx(gray, cv2.MORPH_CLOSE, kernel, borderType=cv2.BORDER_REPLICATE)
    ground = cv2.blur(ground.astype(np.float32), (size, size), borderType=cv2.BORDER_REPLICATE)
    flat = 255.0 * gray.astype(np.float32) / np.maximum(ground, 1.0)
    return np.asarray(np.clip(np.rint(flat), 0, 255), dtype=np.uint8)


def binarize(gray: Gray, level: int) -> Mask:
    """Ink mask ``gray < level``."""
    return np.asarray(gray < level)


def remove_speckles(mask: Mask, min_area: int) -> Mask:
    """Drop ink components smaller than ``min_area`` pixels and fill holes smaller than it.

    Ink is 8-connected and background 4-connected (the pair that makes outlines and holes
    of a binary image consistent, as ``cv2.findContours`` sees them).
    """
    return ink_components(mask, min_area)[0]


def ink_components(
    mask: Mask, min_area: int
) -> tuple[Mask, int, npt.NDArray[np.int32], npt.NDArray[np.int32]]:
    """Run :func:`remove_speckles` and label the cleaned mask's 8-connected components.

    Returns the mask, and count, labels and stats as ``cv2.connectedComponentsWithStats``
    gives them for it.

    The labelling that found the specks serves for the result unless a hole was filled (a
    removed speck's label goes, the others close up in the same order, as a new labelling
    numbers them); only then is the cleaned mask labelled again.
    """
    n, labels, stats = _label(mask)
    if min_area <= 1:
        return mask, n, labels, stats
    out = mask.copy()
    small = np.flatnonzero(stats[:, cv2.CC_STAT_AREA] < min_area)
    small = small[small != 0]
    if len(small):
        out[_members(n, small)[labels]] = False
    bg_n, bg_labels, bg_stats, _ = cv2.connectedComponentsWithStats((~out).astype(np.uint8), connectivity=4)
    # a background component touching the border is the ground, never a hole
    touching = np.unique(np.concatenate([bg_labels[0], bg_labels[-1], bg_labels[:, 0], bg_labels[:, -1]]))
    holes = np.flatnonzero(bg_stats[:, cv2.CC_STAT_AREA] < min_area)
    holes = np.setdiff1d(holes[holes != 0], touching)
    ground = ~out
    if len(holes) or not ground.any():
        if len(holes):
            out[_members(bg_n, holes)[bg_labels]] = True
        return (out, *_label(out))
    if len(small):
        keep = np.ones(n, dtype=bool)
        keep[small] = False
        lut = (np.cumsum(keep) - 1).astype(np.int32)
        lut[small] = 0
        labels = lut[labels]
        stats = stats[keep]
        n = int(keep.sum())
        # the ground's row: its box and area with the specks gone
        rows, cols = np.flatnonzero(ground.any(axis=1)), np.flatnonzero(ground.any(axis=0))
        stats[0] = (cols[0], rows[0], cols[-1] - cols[0] + 1, rows[-1] - rows[0] + 1, np.count_nonzero(ground))
    return out, n, labels, stats


def _label(mask: Mask) -> tuple[int, npt.NDArray[np.int32], npt.NDArray[np.int32]]:
    """8-connected components of ``mask``: count, labels and stats, as cv2 gives them."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    return int(n), np.asarray(labels, dtype=np.int32), np.asarray(stats, dtype=np.int32)


def _members(count: int, labels: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
    """A lookup table over ``count`` labels, True at ``labels``: ``table[image]`` is ``np.isin(image, labels)``."""
    table = np.zeros(count, dtype=bool)
    table[labels] = True
    return table


def distance_map(mask: Mask) -> npt.NDArray[np.float32]:
    """Euclidean distance of each ink pixel centre to the nearest ground pixel centre."""
    padded = np.pad(mask, 1).astype(np.uint8)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return np.asarray(dist[1:-1, 1:-1], dtype=np.float32)


def skeleton(mask: Mask) -> Mask:
    """One-pixel-wide skeleton (``skimage.morphology.skeletonize``)."""
    from skimage.morphology import skeletonize

    return np.asarray(skeletonize(mask), dtype=np.bool_)  # type: ignore[no-untyped-call]
