"""Each raster stage on generated images with known answers, measured on the fitted output."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest
from scipy.spatial import cKDTree

from solver.raster import binarize, centerline, salient
from solver.raster.pipeline import VectorizeOptions, vectorize
from tests.raster import images

# images.py draws at 8x in OpenCV's pixel-index convention; in pixel-edge coordinates a
# drawn centre c lies at c + 1/16
OFFSET = 1.0 / 16.0


def sample_segments(segments: list[dict], per: int = 64) -> np.ndarray:
    out = []
    t = np.linspace(0.0, 1.0, per)[:, None]
    for s in segments:
        c = np.asarray(s["points"], dtype=float)
        if s["type"] == "line":
            out.append(c[0] + (c[1] - c[0]) * t)
        elif s["type"] == "quadratic":
            out.append((1 - t) ** 2 * c[0] + 2 * t * (1 - t) * c[1] + t**2 * c[2])
        else:
            pytest.fail(f"unexpected segment type {s['type']}")
    return np.vstack(out)


def test_a_filled_circle_is_one_closed_path_within_half_a_pixel_of_the_circle():
    img = images.filled_circle(200, (100.0, 100.0), 60.0)
    res = vectorize(img, VectorizeOptions(mode="outline"))
    assert len(res["paths"]) == 1
    path = res["paths"][0]
    assert path["closed"] and path["kind"] == "outline" and not path["hole"]
    assert not [p for p in path["points"] if p["kind"] == "corner"]
    pts = sample_segments(path["segments"])
    radial = np.hypot(pts[:, 0] - 100 - OFFSET, pts[:, 1] - 100 - OFFSET) - 60.0
    assert np.abs(radial).max() < 0.5, np.abs(radial).max()
    assert path["diagnostics"]["within_tolerance"]


@pytest.mark.parametrize(
    ("family", "kind"), [("epsilon", "cubic"), ("epsilon-trig", "trig"), ("rational", "rational")]
)
def test_every_family_fits_a_filled_circle_within_tolerance(family, kind):
    """The ``family`` option: the path's segments are that family's, and the fitted curve
    (evaluated in its own basis) stays within the tolerance (1 px) of the true circle: the
    trigonometric basis at its default a = 0.75 passes 0.7 px inside between its points,
    where κ stays within 0.5 px (above)."""
    from solver import bases
    from solver.segments import SegmentSet

    img = images.filled_circle(200, (100.0, 100.0), 60.0)
    path = vectorize(img, VectorizeOptions(mode="outline", family=family))["paths"][0]
    assert {s["type"] for s in path["segments"]} == {kind}
    assert path["diagnostics"]["converged"] and path["diagnostics"]["within_tolerance"]
    ctrl = np.array([s["points"] for s in path["segments"]])
    if kind == "cubic":
        ss = SegmentSet(ctrl)
    else:
        shape = [s["weight"] if kind == "rational" else s["a"] for s in path["segments"]]
        ss = SegmentSet(ctrl, bases.RATIONAL if kind == "rational" else bases.TRIG, np.array(shape))
    u = np.linspace(0.0, 1.0, 65)
    on = ss.evaluate(np.repeat(np.arange(len(ctrl)), len(u)), np.tile(u, len(ctrl)))
    radial = np.hypot(on[:, 0] - 100 - OFFSET, on[:, 1] - 100 - OFFSET) - 60.0
    assert np.abs(radial).max() < VectorizeOptions().tolerance, np.abs(radial).max()


def test_rational_outlines_use_the_clamped_rule_at_the_vectorize_tension():
    """``family: rational`` fits traced pieces with the clamped rule at RATIONAL_TENSION
    (not μ = 1, where traced outlines solve slowly): every returned weight is the rule's at
    that tension, measured on the returned segments, and the path says so."""
    from solver import rational
    from solver.raster.pipeline import RATIONAL_TENSION

    img = images.filled_circle(200, (100.0, 100.0), 60.0)
    path = vectorize(img, VectorizeOptions(mode="outline", family="rational"))["paths"][0]
    assert RATIONAL_TENSION > 1.0
    for seg in path["segments"]:
        q0, c, q2 = np.asarray(seg["points"])
        rule = rational.weight(rational.CLAMPED, RATIONAL_TENSION, *(q0 - c), *(q2 - c))[0]
        assert abs(seg["weight"] - rule) <= 1e-9 * rule, (seg["weight"], rule)
        at_one = rational.weight(rational.CLAMPED, 1.0, *(q0 - c), *(q2 - c))[0]
        assert abs(seg["weight"] - at_one) > 1e-6 * at_one  # not the rule's own tension
    assert any(f"tension {RATIONAL_TENSION:g}" in note for note in path["diagnostics"]["notes"])


def test_a_filled_star_gives_its_ten_corners_as_corner_points():
    img, corners = images.filled_star(300)
    res = vectorize(img, VectorizeOptions(mode="outline"))
    assert len(res["paths"]) == 1
    found = np.array([p["position"] for p in res["paths"][0]["points"] if p["kind"] == "corner"])
    assert len(found) == 10
    d, _ = cKDTree(found).query(corners + OFFSET)
    assert d.max() < 2.0, d
    # straight sides between corners: few segments
    assert res["segments"] <= 20
    # lines from corner to corner, without a collinearity note for each
    from solver.fitting import LINE_NOTE

    assert any(s["type"] == "line" for s in res["paths"][0]["segments"])
    assert LINE_NOTE not in res["paths"][0]["diagnostics"]["notes"]


def _corner_points(img: np.ndarray, detector: str) -> np.ndarray:
    res = vectorize(img, VectorizeOptions(mode="outline", detector=detector))
    assert len(res["paths"]) == 1
    return np.array([p["position"] for p in res["paths"][0]["points"] if p["kind"] == "corner"])


@pytest.mark.parametrize("detector", ["classical", "learned"])
@pytest.mark.parametrize("shape", [*images.BLOCK_SHAPES, "turned E"])
def test_block_letters_and_bars_keep_every_vertex_as_a_corner(detector, shape):
    """Square ends and right angles of block glyphs are corner points with either detector.

    Until session 29 the learned model had seen no such shapes (its sketches were smooth
    curves and polygons with long sides) and took a bar's square end for a round cap: the
    corners of an L's foot, a T's bar and an E's arms came out rounded, as curvature maxima.
    """
    pts = np.asarray(images.BLOCK_SHAPES["E" if shape == "turned E" else shape], dtype=float)
    if shape == "turned E":
        a = np.radians(20.0)
        pts = (pts - 62.0) @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]]) + 62.0
    img = images.filled_polygon((124, 124), pts)
    found = _corner_points(img, detector)
    assert len(found) == len(pts), found
    d, _ = cKDTree(found).query(pts + OFFSET)
    assert d.max() < 1.5, d


@pytest.mark.parametrize("detector", ["classical", "learned"])
@pytest.mark.parametrize(("size", "pad"), [((63, 22), 0), ((63, 22), 5), ((80, 40), 5)])
def test_small_rectangles_have_four_corners_with_either_detector(detector, size, pad):
    """A small filled rectangle, also one that fills its image (its edges at the border), has its
    four vertices as corner points. The learned model had found none on 63 × 22 (ten curvature
    maxima instead, and the fit then inserted points along every side)."""
    w, h = size
    img = np.full((h + 2 * pad, w + 2 * pad), 255, np.uint8)
    img[pad : pad + h, pad : pad + w] = 0
    found = _corner_points(img, detector)
    want = np.array([(pad, pad), (pad + w, pad), (pad + w, pad + h), (pad, pad + h)], dtype=float)
    assert len(found) == 4, found
    d, _ = cKDTree(found).query(want)
    # the outline runs along the border pixels' edges half a pixel in where the ink fills the image
    assert d.max() < (1.0 if pad else 1.5), d


def _staircase(step: float, degrees: float) -> np.ndarray:
    """The vertices of a block with three steps ``step`` px deep down its right side, turned by ``degrees``."""
    pts = [(30.0, 20.0), (70.0, 20.0), (70.0, 50.0)]
    x, y = 70.0, 50.0
    for k in range(3):
        x -= step
        pts.append((x, y))
        if k < 2:
            y += 14.0
            pts.append((x, y))
    pts += [(x, 104.0), (30.0, 104.0)]
    a = np.radians(degrees)
    centre = np.array([62.0, 62.0])
    return (np.array(pts) - centre) @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]]) + centre


@pytest.mark.parametrize("detector, step", [(d, s) for d in ("classical", "learned") for s in (4, 5, 6, 8, 11)])
@pytest.mark.parametrize("degrees", [0, 11, 30, 45, 80])
def test_the_two_corners_of_a_small_step_are_both_corners(detector, step, degrees):
    """Each step of a staircase, its two opposite right angles 4–11 px apart, keeps both as
    corners within 1 px of their vertices with either detector, and the outline is its ten
    straight sides. The classical corner suppression
    keeps the largest turn within 3 windows (10.5 px here): it had taken one of each step's
    corners (a blocky glyph's 7 px steps came out with one corner and a rounded bend each;
    ``salient.STEPS``). The learned model's corner score is one plateau across a 5–6 px step,
    whose middle, on the tread, turns by little: it had made a curvature maximum there (4 of
    the 10 corners found at 5 px; ``learned.PLATEAU_TURNS``). Across a 4 px step the corner
    test's turn peaks ~3.5 px up each riser: a step's corners sit where the turn across 1 px
    chords peaks (``salient.STEP_PLACE``; 3 of the 10 had been 4 px off), each scored by the
    turn it was found by (the corner test's turn where it now sits can be 10°, and a classical
    corner's score is its turn / 180°). The learned detector's 4 px staircase at 0° kept nine,
    and with 11 px steps (the last one leaves a 7 px foot, a short bar's square end) it lost a
    corner of the foot at 3 of the 5 angles, until session 45 (``learned.RUN_CORNERS``)."""
    pts = _staircase(step, degrees)
    res = vectorize(images.filled_polygon((124, 124), pts), VectorizeOptions(mode="outline", detector=detector))
    (path,) = res["paths"]
    found = np.array([p["position"] for p in path["points"] if p["kind"] == "corner"])
    assert len(found) == len(pts), found
    d, _ = cKDTree(found).query(pts + OFFSET)
    assert d.max() < 1.0, d
    assert len(path["segments"]) == len(pts)
    scores = [p["score"] for p in path["points"] if p["kind"] == "corner"]
    assert min(scores) >= 55.0 / 180.0, scores  # past the default corner angle, 55°


def _turned_bar(width: float, degrees: float) -> np.ndarray:
    """The vertices of an 80 px bar ``width`` px thick, turned by ``degrees`` about its centre."""
    pts = np.array([(20, 56), (100, 56), (100, 56 + width), (20, 56 + width)], dtype=float)
    a = np.radians(degrees)
    centre = pts.mean(axis=0)
    return (pts - centre) @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]]) + centre


@pytest.mark.parametrize("detector", ["classical", "learned"])
@pytest.mark.parametrize("width", [4, 5, 6, 7, 8, 10, 12])
@pytest.mark.parametrize("degrees", [0, 17, 30, 45, 71])
def test_thin_bars_keep_both_corners_of_each_square_end(detector, width, degrees):
    """A bar 4–12 px thick has four corners, each within half a pixel of its vertex, with either detector.

    A 4–7 px bar's square end is narrower than the corner test's window, which sees one turn of ~180° in
    its middle: until session 30 the classical detector (the default) made one corner of it
    there, and the fit a pointed end (``salient.split_ends`` splits it again), and a corner's
    side line ran across the other corner, putting it 2.5 px off the ink
    (``fit.corner_positions`` now stops each side short of the next corner, and fits a short
    end's line to its middle). A 4 px end (session 31) is one broad peak to the split's 1 px
    chords: 0.5 px chords find its two corners (``salient.SPLIT_FINE_PX``), and its middle
    has too few samples beyond ``near // 2`` for a line (the corners had stayed at the traced
    rounding, 0.7 px off, and the fit inserted points along the sides).

    An 8 px end is 2–3 corner windows wide (3 px): the classical corner test's wider turn spans
    both of its right angles, so neither passed the concentration test (at 17° the bar had no
    corner and 9 segments, at 30° one, at 71° two, until session 45: ``salient.WIDE_ENDS``).
    """
    pts = _turned_bar(width, degrees)
    res = vectorize(images.filled_polygon((124, 124), pts), VectorizeOptions(mode="outline", detector=detector))
    (path,) = res["paths"]
    found = np.array([p["position"] for p in path["points"] if p["kind"] == "corner"])
    assert len(found) == 4, found
    d, _ = cKDTree(found).query(pts + OFFSET)
    assert d.max() < 0.5, d  # 0.7 px, the traced rounding, while the end's side had no line
    assert len(path["segments"]) == 4  # four straight sides: nothing inserted along them


def _turned(pts: list[tuple[float, float]], degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    centre = np.array([62.0, 62.0])
    return (np.asarray(pts, dtype=float) - centre) @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]]) + centre


@pytest.mark.parametrize("detector", ["classical", "learned"])
@pytest.mark.parametrize("shape", ["tee", "ell"])
@pytest.mark.parametrize("width", [6.0, 8.0])
def test_block_letters_keep_every_corner(detector, shape, width):
    """A T and an L of bars 6–8 px thick, turned 0°–88° in 11° steps, keep every vertex as a corner
    within 1 px, and every side is one segment. With the learned detector the two corners of a bar's
    end are two saturated plateaus of the corner probability, 14 samples apart: within the second
    suppression's window the slightly higher one's edge suppressed the other whole, and the T lost a
    corner of each bar end at 2 (6 px) and 4 (8 px) of the 9 angles, the L one at 77° (8 px), until
    session 45 (``learned.RUN_CORNERS``)."""
    h = width / 2.0
    if shape == "tee":
        outline = [(25.0, 30.0), (99.0, 30.0), (99.0, 30.0 + width), (62.0 + h, 30.0 + width), (62.0 + h, 98.0),
                   (62.0 - h, 98.0), (62.0 - h, 30.0 + width), (25.0, 30.0 + width)]  # fmt: skip
    else:
        outline = [(30.0, 25.0), (30.0 + width, 25.0), (30.0 + width, 95.0 - width), (95.0, 95.0 - width),
                   (95.0, 95.0), (30.0, 95.0)]  # fmt: skip
    for degrees in range(0, 90, 11):
        pts = _turned(outline, degrees)
        res = vectorize(images.filled_polygon((124, 124), pts), VectorizeOptions(mode="outline", detector=detector))
        (path,) = res["paths"]
        found = np.array([p["position"] for p in path["points"] if p["kind"] == "corner"])
        assert len(found) == len(pts), (degrees, found)
        d, _ = cKDTree(found).query(pts + OFFSET)
        assert d.max() < 1.0, (degrees, d)
        assert len(path["segments"]) == len(pts), degrees


def _outline_points(boundary: np.ndarray, step: float = 0.05) -> np.ndarray:
    """A closed polygon's boundary sampled every ``step`` px."""
    ring = np.vstack([boundary, boundary[:1]])
    out = []
    for a, b in zip(ring[:-1], ring[1:], strict=True):
        count = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        out.append(a + np.linspace(0.0, 1.0, count, endpoint=False)[:, None] * (b - a))
    return np.vstack(out)


def _stray(path: dict, boundary: np.ndarray) -> float:
    """The largest distance between a fitted path and the true outline, either way (px)."""
    curve = sample_segments(path["segments"], per=256)
    true = _outline_points(boundary + OFFSET)
    return float(max(cKDTree(true).query(curve)[0].max(), cKDTree(curve).query(true)[0].max()))


@pytest.mark.parametrize("detector", ["classical", "learned"])
@pytest.mark.parametrize("radius", [3.0, 4.0, 6.0])
def test_rounded_corners_are_fitted_round_within_tolerance(detector, radius):
    """An 80 × 50 px rectangle whose corners are rounded with a radius of 3–6 px, turned 0°–77°
    in 11° steps: its corners are no corner points, and the fitted curve stays within the
    tolerance (1 px) of the true outline both ways, with a note saying so. Both detectors call
    such corners corners (their turn is concentrated within the corner test's window), and until
    session 46 each came out a sharp corner where the sides' lines meet, 1.3 / 1.7 / 2.2 px off
    the rounded ink at r = 3 / 4 / 6, the trace beside it not checked (``fit.ROUNDED_CORNERS``)."""
    for degrees in range(0, 80, 11):
        img, boundary = images.rounded_rectangle(140, 80.0, 50.0, radius, degrees)
        (path,) = vectorize(img, VectorizeOptions(mode="outline", detector=detector))["paths"]
        assert not [p for p in path["points"] if p["kind"] == "corner"], degrees
        assert _stray(path, boundary) <= path["diagnostics"]["tolerance"] == 1.0, (degrees, _stray(path, boundary))
        assert any("the image rounds" in note for note in path["diagnostics"]["notes"]), degrees


@pytest.mark.parametrize("blur", [0.0, 1.0, 1.5])
def test_sharp_corners_stay_corners_when_the_image_is_blurred(blur):
    """Squares, triangles and pentagons (sides 21–78 px, three turns each) and a five-pointed star
    keep every vertex as a corner when the image is blurred by a Gaussian of up to 1.5 px: blur
    rounds a sharp corner's trace as a drawn rounding does, and the rounded-corner test allows for
    the blur it measures along the edge (``pipeline.corner_rounding``, ``outline.edge_blur``). A
    rectangle with 6 px corners blurred as much still has no corner points."""
    import cv2

    def blurred(img: np.ndarray) -> np.ndarray:
        return img if blur == 0.0 else cv2.GaussianBlur(img, (0, 0), blur)

    shapes = []
    for k in (3, 4, 5):
        for radius in (25.0, 45.0):
            for degrees in (0.0, 13.0, 29.0):
                t = np.radians(degrees) + np.arange(k) * 2 * np.pi / k
                shapes.append(np.column_stack([62 + radius * np.cos(t), 62 + radius * np.sin(t)]))
    for pts in shapes:
        (path,) = vectorize(blurred(images.filled_polygon((124, 124), pts)), VectorizeOptions(mode="outline"))["paths"]
        found = np.array([p["position"] for p in path["points"] if p["kind"] == "corner"]).reshape(-1, 2)
        assert len(found) == len(pts), (len(pts), found)
        assert cKDTree(found).query(pts + OFFSET)[0].max() < 1.0
    star, tips = images.filled_star()
    (path,) = vectorize(blurred(star), VectorizeOptions(mode="outline"))["paths"]
    assert sum(p["kind"] == "corner" for p in path["points"]) == len(tips)
    img, _ = images.rounded_rectangle(140, 80.0, 50.0, 6.0, 21.0)
    (path,) = vectorize(blurred(img), VectorizeOptions(mode="outline"))["paths"]
    assert not [p for p in path["points"] if p["kind"] == "corner"]


def test_sharp_corners_of_two_level_images_stay_corners():
    """Squares (radius 25 and 45 px) turned 39°–51° in 2° steps, drawn two-level (0 / 255): every
    vertex stays a corner. Near-diagonal sides are pixel staircases, and the smoothed trace of such
    a corner passes its vertex farther than anti-aliased ink's does (up to 1.30 px / cos 45° = 1.84 px at 41°
    and 49°): ``pipeline.ROUND_TWO_LEVEL`` allows for it, and without it the 25 px square at 49° lost
    three of its corners to the rounded-corner test."""
    for radius in (25.0, 45.0):
        for degrees in range(39, 52, 2):
            t = np.radians(degrees) + np.arange(4) * np.pi / 2
            pts = np.column_stack([62 + radius * np.cos(t), 62 + radius * np.sin(t)])
            img = np.where(images.filled_polygon((124, 124), pts) < 128, 0, 255).astype(np.uint8)
            (path,) = vectorize(img, VectorizeOptions(mode="outline"))["paths"]
            assert [p["kind"] for p in path["points"]].count("corner") == 4, (radius, degrees)


@pytest.mark.parametrize("degrees", [0.0, 33.0, 71.0])
def test_a_crescent_s_cusps_are_corners_at_its_tips(degrees):
    """A crescent (a disc of radius 40 px less one of 35 px 20 px off centre), turned 0°–71°: its two
    cusps are corners within 1 px of where the circles meet (the trace ends about 0.5 px short of
    them, where the ink is too thin to reach half coverage), and nothing else is. A cusp is a spike
    whose sides curve unlike each other, and the corner test's turn (chords 4–8 px away) peaks
    inside the ink: until session 46 the cusps came out 2.5–3 px short of the tips, with a
    curvature maximum inserted at each tip, 8–9 segments and the curve 1.6–2 px off the tip
    (``salient.SPIKE_PLACE``: now 6 segments)."""
    img, cusps = images.crescent(degrees=degrees)
    (path,) = vectorize(img, VectorizeOptions(mode="outline"))["paths"]
    found = np.array([p["position"] for p in path["points"] if p["kind"] == "corner"])
    assert len(found) == 2, found
    assert cKDTree(found).query(cusps + OFFSET)[0].max() < 1.0, (found, cusps)
    assert len(path["segments"]) <= 7, len(path["segments"])


@pytest.mark.parametrize("radius", [0.0, 2.0])
def test_a_rectangle_with_corners_sharp_to_the_tolerance_stays_within_it(radius):
    """A rectangle with sharp corners keeps its four corners and four line segments, turned 0°–77°;
    rounded by 2 px (a sharp corner there is 0.83 px off the arc, about the trace's own rounding
    of a sharp corner plus the test's margin) its corners may come out either way, and the curve
    stays within the tolerance (1 px) of the true outline either way."""
    for degrees in range(0, 80, 11):
        img, boundary = images.rounded_rectangle(140, 80.0, 50.0, radius, degrees)
        (path,) = vectorize(img, VectorizeOptions(mode="outline"))["paths"]
        if radius == 0.0:
            assert [p["kind"] for p in path["points"]].count("corner") == 4, degrees
            assert [s["type"] for s in path["segments"]] == ["line"] * 4, degrees
        assert _stray(path, boundary) <= 1.0, (degrees, _stray(path, boundary))


def test_a_turned_bar_has_four_straight_sides():
    """An 11 × 64 px bar turned 0°–77° in 7° steps is four corners and four line segments at
    every angle. At 63° one long side had two points and two curves mid-side before
    ``fit.JOIN_SIDES``: the straight stretches' splitting had cut it in two there. (At 84° the
    trace of a side 6° off vertical ripples ±0.1 px, and the stretches' 0.15 px test keeps
    only part of it: a curve point on each side of that part, 5 segments; not fixed.)"""
    corners = np.array([(40.0, 30.0), (51.0, 30.0), (51.0, 94.0), (40.0, 94.0)])
    centre = np.array([62.0, 62.0])
    for degrees in range(0, 80, 7):
        a = np.radians(degrees)
        pts = (corners - centre) @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]]) + centre
        (path,) = vectorize(images.filled_polygon((124, 124), pts), VectorizeOptions(mode="outline"))["paths"]
        kinds = [p["kind"] for p in path["points"]]
        assert kinds.count("corner") == 4 and len(path["segments"]) == 4, (degrees, kinds)
        assert all(seg["type"] == "line" for seg in path["segments"]), (degrees, [s["type"] for s in path["segments"]])


@pytest.mark.parametrize(
    ("detector", "width"),
    [*(("classical", w) for w in (3.0, 4.0, 4.5, 5.0, 6.0, 7.0)), *(("learned", w) for w in (4.5, 5.0, 6.0, 7.0))],
)
def test_round_caps_of_turned_strokes_stay_one_point(detector, width):
    """A round-capped stroke (cv2.polylines) 3–7 px thick, turned by 0–84°, has at most one
    corner per cap with the classical detector: the split of square ends (its 0.5 px chords
    too, ``salient.SPLIT_FINE_PX``) leaves round caps alone. The learned detector's pair of
    corners on a 6 px cap at 14° (one of them off the ink) is one corner since session 31
    (``salient.PAIR_MERGE``), and on its 4.5–5 px caps since session 40 (``learned.detect`` had
    taken the split's answer only where it changed the number of corners)."""
    for degrees in range(0, 90, 14):
        a = np.radians(degrees)
        centre, half = np.array([62.0, 62.0]), 40.0 * np.array([np.cos(a), np.sin(a)])
        img = images.polyline_stroke(124, [tuple(centre - half), tuple(centre + half)], width)
        res = vectorize(img, VectorizeOptions(mode="outline", detector=detector))
        corners = [p["position"] for path in res["paths"] for p in path["points"] if p["kind"] == "corner"]
        assert len(corners) <= 2, (degrees, corners)


@pytest.mark.parametrize("detector", ["classical", "learned"])
@pytest.mark.parametrize("width", [8.0, 10.0, 12.0, 14.0])
def test_round_caps_of_thick_strokes_have_no_corner(detector, width):
    """A round-capped stroke 8–14 px thick, turned by 0–84°, has no corner with either detector:
    its caps are half circles. Across the corner test's chords (1–2 windows, 3–8 px) a cap turns
    by ~90°–120°, past the corner angle, but twice as much across chords twice as far, which the
    classical test takes for an arc. The learned detector had no such test, and put one or two
    corners on each cap (25–47 on 13 strokes of each width turned 0°–84°; since session 45 none:
    ``learned.CAP_CHECK``)."""
    for degrees in range(0, 90, 14):
        a = np.radians(degrees)
        centre, half = np.array([100.0, 100.0]), 60.0 * np.array([np.cos(a), np.sin(a)])
        img = images.stadium(200, tuple(centre - half), tuple(centre + half), width)
        res = vectorize(img, VectorizeOptions(mode="outline", detector=detector))
        corners = [p["position"] for path in res["paths"] for p in path["points"] if p["kind"] == "corner"]
        assert not corners, (degrees, corners)


@pytest.mark.parametrize("width", [5.0, 6.0, 7.0])
def test_round_caps_of_thin_strokes_are_not_split_into_two_corners(width):
    """A round cap turns by ~180° as a square end does, but evenly: the classical detector keeps
    one point there (a spike's tip, one sharp turn, stays one corner too: the star test)."""
    res = vectorize(images.stadium(200, width=width), VectorizeOptions(mode="outline"))
    (path,) = res["paths"]
    corners = np.array([p["position"] for p in path["points"] if p["kind"] == "corner"]).reshape(-1, 2)
    assert len(corners) <= 2, corners
    assert len(corners) == 0 or abs(corners[:, 0] - 100.0).min() > 55.0, corners  # at the caps, x = 40 / 160


@pytest.mark.parametrize("detector", ["classical", "learned"])
def test_corner_sensitivity_means_the_same_turn_for_either_detector(detector):
    """``corner_sensitivity`` 0 makes only turns over 100° corners: a rectangle's 90° vertices are
    not corners then, with the learned detector as with the classical one (its probability alone
    had made corners of turns of ~20° on a wobbly outline); at the default 0.5 (55°) they are."""
    img = images.filled_polygon((124, 124), np.asarray(images.BLOCK_SHAPES["L"], dtype=float))
    for sensitivity, corners in ((0.0, 0), (0.5, 6)):
        res = vectorize(img, VectorizeOptions(mode="outline", detector=detector, corner_sensitivity=sensitivity))
        assert sum(p["kind"] == "corner" for p in res["paths"][0]["points"]) == corners, sensitivity


def test_the_learned_detector_finds_no_corners_on_a_smooth_wobbly_outline(shared_dir):
    """syn_wobbly_loop is a hand-drawn-like loop: curvature maxima, no corners (its ground truth)."""
    import cv2

    gray = cv2.imread(str(shared_dir / "raster-samples" / "syn_wobbly_loop.png"), cv2.IMREAD_GRAYSCALE)
    res = vectorize(gray, VectorizeOptions(mode="outline", detector="learned"))
    assert len(res["paths"]) == 2
    assert all(p["kind"] != "corner" for path in res["paths"] for p in path["points"])


def test_the_reference_star_tips_are_all_corner_points(shared_dir):
    import cv2

    gray = cv2.imread(str(shared_dir / "raster-samples" / "syn_star_filled.png"), cv2.IMREAD_GRAYSCALE)
    truth = (
        np.asarray(
            json.loads((shared_dir / "raster-samples" / "ground_truth.json").read_text())["syn_star_filled"][
                "corners"
            ]
        )
        + 0.5
    )  # fmt: skip  (ground truth: pixel centres at integers)
    res = vectorize(gray)
    found = np.array(
        [p["position"] for path in res["paths"] for p in path["points"] if p["kind"] == "corner"]
    )
    d, _ = cKDTree(found).query(truth)
    assert len(found) == 10 and d.max() < 3.0, (
        len(found),
        d,
    )  # the raster is ~0.5 px fat: tips lie ~2 px out


def test_light_ink_on_a_dark_ground_is_traced_as_the_same_shapes():
    """A white star on black, with ``ink: light`` (or ``auto``, from the black border), gives
    the paths the black star on white gives, number for number, not a frame with a star hole;
    a threshold T of light ink (ink: gray >= T) is the dark ink's 256 - T."""
    img, _ = images.filled_star(300)
    neg = 255 - img
    dark = vectorize(img, VectorizeOptions(mode="outline"))
    assert dark["image"]["ink"] == "dark" and 'fill="#000"' in dark["svg"] and "<rect" not in dark["svg"]
    for ink in ("light", "auto"):
        light = vectorize(neg, VectorizeOptions(mode="outline", ink=ink))
        assert light["image"]["ink"] == "light"
        assert light["paths"] == dark["paths"] and [p["hole"] for p in light["paths"]] == [False]
        assert light["image"]["threshold"] == 256 - dark["image"]["threshold"]
        # drawn as the image shows it: white ink on a black ground
        assert light["svg"].split(">")[1].startswith('<rect width="300" height="300" fill="#000"/')
        assert 'fill="#fff" fill-rule="evenodd"' in light["svg"]
    # read as dark ink, the black ground is the shape and the star a hole in it
    assert sorted(p["hole"] for p in vectorize(neg, VectorizeOptions(mode="outline"))["paths"]) == [False, True]
    given = vectorize(neg, VectorizeOptions(mode="outline", ink="light", threshold=100))
    assert given["image"]["threshold"] == 100
    assert given["paths"] == vectorize(img, VectorizeOptions(mode="outline", threshold=156))["paths"]
    # a light ring in auto mode is a light stroke
    ring = vectorize(255 - images.ring(200, (100.0, 100.0), 60.0, 8.0), VectorizeOptions(ink="auto"))
    assert [p["kind"] for p in ring["paths"]] == ["centerline"] and 'stroke="#fff"' in ring["svg"]


def test_a_ring_is_an_outline_with_a_hole_and_a_closed_centreline():
    img = images.ring(200, (100.0, 100.0), 60.0, 8.0)
    outl = vectorize(img, VectorizeOptions(mode="outline"))
    assert sorted(p["hole"] for p in outl["paths"]) == [False, True]
    assert 'fill-rule="evenodd"' in outl["svg"]
    cl = vectorize(img, VectorizeOptions(mode="centerline"))
    assert len(cl["paths"]) == 1 and cl["paths"][0]["closed"]
    path = cl["paths"][0]
    assert abs(path["width"] - 8.0) < 1.0
    pts = sample_segments(path["segments"])
    radial = np.hypot(pts[:, 0] - 100 - OFFSET, pts[:, 1] - 100 - OFFSET) - 60.0
    assert np.abs(radial).max() < 0.5, np.abs(radial).max()
    assert 'stroke-width="' in cl["svg"]
    # auto: an even, thin ring is a stroke
    assert vectorize(img)["paths"][0]["kind"] == "centerline"


def _classified(img: np.ndarray) -> list[tuple[float | None, bool, float]]:
    """Per ink component: the reduced copy's outline width (None: undecided), and the full
    skeleton's verdict (stroke?) and median width."""
    from solver.raster import pipeline

    mask, n, labels, stats = binarize.ink_components(binarize.binarize(img, binarize.ink_threshold(img, None)), 4)
    dist = binarize.distance_map(mask)
    out = []
    for c in range(1, n):
        x0, y0, bw, bh = (int(v) for v in stats[c, :4])
        sub = labels[y0 : y0 + bh, x0 : x0 + bw] == c
        d = dist[y0 : y0 + bh, x0 : x0 + bw]
        w, p90 = pipeline.component_width(d, binarize.skeleton(sub))
        radius = float(d[sub].max())
        out.append((pipeline.coarse_outline_width(sub, radius, (bw, bh)), pipeline.is_stroke(w, p90, (bw, bh)), w))
    return out


def test_auto_classifies_thick_components_on_a_reduced_copy_as_the_full_skeleton_does():
    """A thick filled shape is decided on a reduced copy (no full thinning), as its full
    skeleton decides it; a thick but even stroke near the rule's bound is left to the full
    skeleton; and the answer is the outline mode's."""
    import cv2

    from solver.raster.pipeline import OUTLINE_WIDTH_CAP

    disc = images.filled_circle(400, (200.0, 200.0), 150.0)
    star, _ = images.filled_star(600, centre=(300.0, 300.0), outer=280.0, inner=140.0)
    ring = images.ring(1000, (500.0, 500.0), 440.0, 96.0)  # 96 px wide; 8% of its box's diagonal: 110 px
    decided = []
    for img in (disc, star, ring):
        (coarse, full_stroke, full_width), = _classified(img)
        if coarse is not None:
            assert not full_stroke and full_width >= OUTLINE_WIDTH_CAP
        decided.append(coarse is not None)
    assert decided == [True, True, False]
    assert _classified(ring)[0][1]  # the full skeleton: a stroke
    # sketches of the held-out generator, enlarged: whatever the copy decides, the skeleton does too
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
    import synthetic

    agree = 0
    for seed in range(900_000, 900_006):
        big = cv2.resize(synthetic.make(seed).image, None, fx=3, fy=3, interpolation=cv2.INTER_CUBIC)
        for coarse, full_stroke, full_width in _classified(big):
            if coarse is not None:
                assert not full_stroke and full_width >= OUTLINE_WIDTH_CAP
                agree += 1
    assert agree >= 1
    assert vectorize(disc)["svg"] == vectorize(disc, VectorizeOptions(mode="outline"))["svg"]


def test_auto_decides_by_the_reduced_copy_alone_past_the_thinning_budget_and_says_so(shared_dir):
    """Where the full skeleton would cost more than the thinning budget, a component the
    reduced copy leaves within the margin is classified by the copy itself, and its paths say
    so; within the budget it is thinned in full, without the note."""
    import cv2

    horse = cv2.imread(str(shared_dir / "raster-samples" / "sk_horse.png"), cv2.IMREAD_GRAYSCALE)
    horse = cv2.resize(horse, None, fx=2, fy=2, interpolation=cv2.INTER_CUBIC)  # its width resolved at 3x less
    within = vectorize(horse)  # the horse: within the margin, thinned in full (~40 million passes)
    assert not any("reduced" in n for p in within["paths"] for n in p["diagnostics"]["notes"])
    past = vectorize(horse, VectorizeOptions(thinning_budget=1.0))
    assert {p["kind"] for p in past["paths"]} == {"outline"}
    assert all(p["diagnostics"]["notes"][0].startswith("auto mode classified this component as an outline on a "
                                                        "reduced copy") for p in past["paths"])  # fmt: skip
    assert past["svg"] == within["svg"] == vectorize(horse, VectorizeOptions(mode="outline"))["svg"]


def _without_guessing(img: np.ndarray, monkeypatch, **options) -> tuple[dict, list[bool]]:
    """``vectorize(img)`` with auto's guess (SPECULATE_RADIUS) on two fit threads, the answer it
    gives without guessing, and what each check of a guess found (timings dropped)."""
    from solver.raster import fit, pipeline

    monkeypatch.setattr(fit, "FIT_THREADS", 2)
    checks: list[bool] = []
    confirm = pipeline.Components.confirm

    def counted(self):
        checks.append(confirm(self))
        return checks[-1]

    monkeypatch.setattr(pipeline.Components, "confirm", counted)
    guessed = vectorize(img, VectorizeOptions(**options))
    monkeypatch.setattr(pipeline, "SPECULATE_RADIUS", np.inf)
    plain = vectorize(img, VectorizeOptions(**options))
    for res in (guessed, plain):
        res.pop("timings")
    assert guessed == plain
    return guessed, checks


def test_auto_thins_a_thick_component_beside_the_fit_and_answers_as_its_skeleton_says(shared_dir, monkeypatch):
    """The horse (thick, left undecided by its reduced copy) is traced and fitted as an outline
    while its full skeleton is computed on a thread; the skeleton agrees, and the answer is the
    one computed with the skeleton first."""
    import cv2

    horse = cv2.imread(str(shared_dir / "raster-samples" / "sk_horse.png"), cv2.IMREAD_GRAYSCALE)
    res, checks = _without_guessing(horse, monkeypatch)
    assert checks == [True]
    assert {p["kind"] for p in res["paths"]} == {"outline"}


def test_a_wrong_guess_of_auto_is_traced_again_as_its_skeleton_says(monkeypatch):
    """A thick but even ring near the stroke rule's bound: taken for an outline while thinned,
    its skeleton says stroke, and the image is traced again: one closed centreline, as without
    the guess. With every component guessed (strokes too) the junction sketch still comes out
    as without guessing."""
    ring = images.ring(1000, (500.0, 500.0), 440.0, 96.0)
    res, checks = _without_guessing(ring, monkeypatch)
    assert checks == [False]
    assert [(p["kind"], p["closed"]) for p in res["paths"]] == [("centerline", True)]
    from solver.raster import pipeline

    monkeypatch.setattr(pipeline, "SPECULATE_RADIUS", 0.0)
    res, checks = _without_guessing(images.tee()[0], monkeypatch)
    assert checks == [False]
    assert {p["kind"] for p in res["paths"]} == {"centerline"}


def test_an_x_crossing_is_two_straight_strokes_and_a_t_keeps_its_bar():
    x_img = images.polyline_stroke(200, [(20, 20), (180, 180)], 6) & images.polyline_stroke(
        200, [(180, 20), (20, 180)], 6
    )
    res = vectorize(x_img, VectorizeOptions(mode="centerline"))
    assert len(res["paths"]) == 2
    for p in res["paths"]:
        ends = np.array([p["points"][0]["position"], p["points"][-1]["position"]])
        assert np.hypot(*(ends[1] - ends[0])) > 200  # each passes straight through the crossing
    assert len(res["junctions"]) == 2  # one crossing, passed by both strokes
    t_img = images.polyline_stroke(200, [(20, 40), (180, 40)], 6) & images.polyline_stroke(
        200, [(100, 40), (100, 180)], 6
    )
    res = vectorize(t_img, VectorizeOptions(mode="centerline"))
    assert len(res["paths"]) == 2
    stem = next(p for p in res["paths"] if "junction" in (p["points"][0]["kind"], p["points"][-1]["kind"]))
    end = next(q for q in (stem["points"][0], stem["points"][-1]) if q["kind"] == "junction")
    assert abs(end["position"][1] - (40 + OFFSET)) < 1.5  # the stem ends on the bar's centreline


def test_reference_junction_sketch_centrelines_are_within_half_a_pixel(shared_dir):
    import cv2

    gray = cv2.imread(str(shared_dir / "raster-samples" / "syn_sketch_junctions.png"), cv2.IMREAD_GRAYSCALE)
    gt = json.loads((shared_dir / "raster-samples" / "ground_truth.json").read_text())["syn_sketch_junctions"]
    truth = []
    for line in gt["centerline"]:
        line = np.asarray(line, float) + 0.5
        for a, b in zip(line[:-1], line[1:], strict=True):
            n = max(2, int(np.hypot(*(b - a)) / 0.1))
            truth.append(a + (b - a) * np.linspace(0, 1, n)[:, None])
    tree = cKDTree(np.vstack(truth))
    res = vectorize(gray, VectorizeOptions(mode="centerline"))
    # T: bar + stem; X: two strokes; V: one stroke with a corner; S: one stroke
    assert len(res["paths"]) == 6
    assert sum(p["kind"] == "corner" for path in res["paths"] for p in path["points"]) >= 1
    dists = np.concatenate([tree.query(sample_segments(p["segments"]))[0] for p in res["paths"]])
    assert dists.mean() < 0.5, dists.mean()


def test_speckles_are_removed_and_holes_smaller_than_speckle_filled():
    img = images.filled_circle(200, (100.0, 100.0), 50.0)
    img[10:12, 10:12] = 0  # a 4-px speck
    img[100:102, 100:102] = 255  # a 4-px hole
    mask = binarize.remove_speckles(binarize.binarize(img, 128), 5)
    assert not mask[10:12, 10:12].any() and mask[100:102, 100:102].all()
    assert len(vectorize(img, VectorizeOptions(mode="outline", speckle=5))["paths"]) == 1


@pytest.mark.parametrize("seed", range(12))
def test_ink_components_are_the_labelling_of_the_cleaned_mask(seed):
    """``ink_components`` reuses the speck search's labelling: it must be exactly what cv2
    gives for the cleaned mask (labels, count, stats, the ground's row included), whether
    specks went, holes were filled, both or neither."""
    import cv2

    rng = np.random.default_rng(seed)
    size = int(rng.integers(20, 90))
    field = cv2.GaussianBlur(rng.random((size, size)), (0, 0), float(rng.uniform(0.6, 2.5)))
    mask = field < np.quantile(field, rng.uniform(0.2, 0.8))
    for min_area in (0, 1, 4, 12):
        out, n, labels, stats = binarize.ink_components(mask, min_area)
        assert np.array_equal(out, binarize.remove_speckles(mask, min_area))
        n2, labels2, stats2, _ = cv2.connectedComponentsWithStats(out.astype(np.uint8), connectivity=8)
        assert n == n2 and np.array_equal(labels, labels2) and np.array_equal(stats, stats2)


def wobbly_shape() -> np.ndarray:
    """A filled wavy loop (anti-aliased), 200 x 200."""
    import cv2

    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    r = 70 + 8 * np.sin(5 * t) + 4 * np.cos(3 * t)
    pts = np.column_stack([100 + r * np.cos(t), 100 + r * np.sin(t)])
    img = np.full((1600, 1600), 255, np.uint8)
    cv2.fillPoly(img, [np.round(pts * 8).astype(np.int32)], 0)
    return np.asarray(cv2.resize(img, (200, 200), interpolation=cv2.INTER_AREA))


def test_fidelity_loop_keeps_every_trace_within_tolerance_on_a_wobbly_shape():
    img = wobbly_shape()
    for tol in (0.5, 1.0):
        res = vectorize(img, VectorizeOptions(mode="outline", tolerance=tol))
        (path,) = res["paths"]
        assert path["diagnostics"]["within_tolerance"], path["diagnostics"]
        assert path["diagnostics"]["max_error"] <= tol


@pytest.mark.parametrize("family", ["kappa", "epsilon"])
def test_kappa_paths_of_the_reference_sketches_keep_a_tight_tolerance(shared_dir, family):
    """At 0.5 px every κ path of the horse and the junction sketch (outlines and centrelines)
    is within tolerance, measured here on dense samples of the returned curves. Until session
    18 the horse's belly and a junction outline's straight side were not (bend points that did
    not help, and projections that overshot on a long segment: 0.5 px for 0.02).

    ``epsilon`` (a = 2/3, the κ-curve as cubics) the same, returned as εκ-curves: through the
    generic εκ solver (before session 19) a horse outline and a junction centreline missed it."""
    import cv2

    from solver.raster import fit, outline, pipeline

    tol = 0.5
    for name in ("sk_horse", "syn_sketch_junctions"):
        gray = cv2.imread(str(shared_dir / "raster-samples" / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
        for mode in ("outline", "centerline"):
            opts = VectorizeOptions(mode=mode, tolerance=tol, family=family)
            _, found = pipeline.traces(gray, opts)
            for tr in found:
                ends = tr.stroke.ends if tr.stroke is not None else ("endpoint", "endpoint")
                fp = pipeline._fit(tr.points, tr.closed, tr.width, opts, ends, zone=tr.reach)
                assert fp is not None and fp.within_tolerance, (name, mode, fp and fp.max_error)
                for c in fp.curves:
                    assert c.family == family
                    if family == "epsilon" and len(c.controls) and c.kinds[0] != "line":
                        assert all(s["type"] == "cubic" and s["a"] == pytest.approx(2 / 3) for s in c.segments)
                dense = []
                for c in fp.curves:  # every 0.01 px or closer
                    length = float(np.hypot(*np.diff(c.controls, axis=1).reshape(-1, 2).T).sum())
                    dense.append(c.evaluate(np.linspace(0.0, len(c.controls), int(length / 0.01) + 2)))
                d, _ = cKDTree(np.vstack(dense)).query(tr.points)
                # the rounded trace next to a corner point is not checked (fit_polyline's zone)
                n = len(tr.points)
                zone = max(2, round(tr.reach / outline.SPACING))
                checked = np.ones(n, bool)
                for i in fp.index[[k == fit.CORNER for k in fp.kind]]:
                    j = i + np.arange(-zone, zone + 1)
                    checked[(j % n) if tr.closed else j[(j >= 0) & (j < n)]] = False
                assert d[checked].max() <= tol + 1e-4, (name, mode, d[checked].max())


def test_every_reported_point_lies_on_its_fitted_curve(shared_dir):
    import cv2

    # points are nudged off the trace (solver.raster.fit._nudge); what is reported must be what
    # the curve went through, in curved pieces between corners (the horse) too
    horse = cv2.imread(str(shared_dir / "raster-samples" / "sk_horse.png"), cv2.IMREAD_GRAYSCALE)
    for image, simplify in ((wobbly_shape(), False), (horse, False), (horse, True)):
        # simplify: the polished positions of the points kept (a removal it rejects leaves none behind)
        res = vectorize(image, VectorizeOptions(mode="outline", simplify=simplify))
        for path in res["paths"]:
            on = sample_segments(path["segments"], per=4001)
            pos = np.array([p["position"] for p in path["points"]])
            d, _ = cKDTree(on).query(pos)
            assert d.max() < 1e-2, d.max()  # sampling resolution; off-trace moves are 0.1–0.5 px


def test_nudging_points_off_the_trace_brings_the_curve_closer(monkeypatch):
    from solver.raster import fit

    monkeypatch.setattr(fit, "FINAL_POLISH_EVALS", 0)  # the final nudges (the other families', simplify's)
    img = wobbly_shape()
    default = vectorize(img, VectorizeOptions(mode="outline"))["paths"][0]
    monkeypatch.setattr(fit, "NUDGE_START", 0.0)  # no nudging inside the refit loop
    final_only = vectorize(img, VectorizeOptions(mode="outline"))["paths"][0]
    monkeypatch.setattr(fit, "NUDGE_FINAL", 0)
    on_trace = vectorize(img, VectorizeOptions(mode="outline"))["paths"][0]
    for p in (default, final_only, on_trace):
        assert p["diagnostics"]["within_tolerance"], p["diagnostics"]
    # the same points, moved: closer to the trace on average and at worst
    assert len(final_only["segments"]) == len(on_trace["segments"])
    assert final_only["diagnostics"]["mean_error"] < 0.95 * on_trace["diagnostics"]["mean_error"]
    assert final_only["diagnostics"]["max_error"] <= on_trace["diagnostics"]["max_error"]
    # nudged refits stop inserting sooner
    assert len(default["segments"]) <= len(on_trace["segments"])


def test_the_final_polish_brings_the_curve_closer_than_the_final_nudges(monkeypatch, shared_dir):
    """κ without simplify ends with a least-squares polish of its points (fit.FINAL_POLISH_EVALS)
    instead of the final nudges: the same points, closer to the trace on average and within
    tolerance, each still within NUDGE_REACH × tolerance of the trace (the curve passes
    through it), and every reported point on its curve."""
    import cv2

    from solver.raster import fit, pipeline

    horse = cv2.imread(str(shared_dir / "raster-samples" / "sk_horse.png"), cv2.IMREAD_GRAYSCALE)
    for image in (wobbly_shape(), horse):
        opts = VectorizeOptions(mode="outline")
        polished = vectorize(image, opts)["paths"]
        with monkeypatch.context() as m:
            m.setattr(fit, "FINAL_POLISH_EVALS", 0)
            nudged = vectorize(image, opts)["paths"]
        assert [len(p["segments"]) for p in polished] == [len(p["segments"]) for p in nudged]
        for p in polished:  # (max_error also counts the rounded trace beside a corner, which is not checked)
            assert p["diagnostics"]["within_tolerance"], p["diagnostics"]
        traced = np.vstack([tr.points for tr in pipeline.traces(image, opts)[1]])
        smooth = np.array([q["position"] for p in polished for q in p["points"] if q["kind"] != "corner"])
        assert cKDTree(traced).query(smooth)[0].max() <= fit.NUDGE_REACH * opts.tolerance + 1e-9
        for p in polished:
            d, _ = cKDTree(sample_segments(p["segments"], per=4001)).query([q["position"] for q in p["points"]])
            assert d.max() < 1e-2
        # the traced samples' mean distance to the curves, measured here on dense samples of both
        near = [cKDTree(np.vstack([sample_segments(p["segments"], per=401) for p in paths])).query(traced)[0]
                for paths in (polished, nudged)]  # fmt: skip
        assert near[0].mean() < 0.95 * near[1].mean(), (near[0].mean(), near[1].mean())


def test_a_thick_straight_stroke_keeps_straight_sides_with_few_points():
    # a κ-curve through collinear points next to a bend rings; straight stretches get one point
    # inset from each end, none inside (solver.raster.fit._straighten)
    img = images.stadium()  # sides y = 94 and 106 for 40 <= x <= 160, round caps
    res = vectorize(img, VectorizeOptions(mode="outline"))
    (path,) = res["paths"]
    assert path["diagnostics"]["within_tolerance"]
    q = sample_segments(path["segments"])
    mid = (q[:, 0] > 50) & (q[:, 0] < 150)
    side = np.minimum(np.abs(q[mid, 1] - 94 - OFFSET), np.abs(q[mid, 1] - 106 - OFFSET))
    assert side.max() < 0.3, side.max()
    on_sides = [p for p in path["points"] if 45 < p["position"][0] < 155]
    assert len(on_sides) <= 4, on_sides  # two per side at most
    assert len(path["segments"]) <= 16


@pytest.mark.parametrize("width", [8.0, 10.0, 12.0])
@pytest.mark.parametrize("angle", [0.0, 45.0])
def test_a_tee_s_straight_sides_run_into_its_junction_corners_without_a_point_beside_them(width, angle):
    # the stem's and the bar's straight stretches end a few px short of the junction's corners
    # (the trace's rounding); the corner is their point there, not an inset point beside it that
    # the κ segment would bend at (solver.raster.fit.STRAIGHT_CORNER)
    from solver.raster import fit

    img, corners = images.tee(width=width, angle=angle)
    (path,) = vectorize(img, VectorizeOptions(mode="outline"))["paths"]
    assert path["diagnostics"]["within_tolerance"], path["diagnostics"]
    pos = np.array([p["position"] for p in path["points"]])
    kinds = [p["kind"] for p in path["points"]]
    gap = np.hypot(*(pos[:, None, :] - corners[None]).transpose(2, 0, 1))  # point × corner
    assert gap.min(axis=0).max() < 0.3, gap.min(axis=0)  # both corners found where the sides meet
    others = gap[[k != "corner" for k in kinds]]
    assert others.min() >= fit.STRAIGHT_CORNER, others.min()
    # and the stem's sides stay straight into the corners
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    q = sample_segments(path["segments"], per=1024) - 120.0 - OFFSET
    x, y = 120.0 + q[:, 0] * c + q[:, 1] * s, 120.0 - q[:, 0] * s + q[:, 1] * c  # in the T's frame
    side = np.abs(np.abs(x - 120.0) - width / 2)
    stem = (side < 1.5) & (y > 60 + width / 2 + 2) & (y < 190)
    assert stem.sum() > 500 and side[stem].max() < 0.5, (stem.sum(), side[stem].max())


@pytest.mark.parametrize(("width", "angle"), [(10.0, 20.0), (12.0, 30.0), (14.0, 0.0)])
def test_points_the_rounds_put_on_a_tee_s_straight_stem_are_dropped_again(monkeypatch, width, angle):
    # the insertion rounds put a point on the stem's straight side before the cap's bends had
    # theirs; the curve without it stays within bounds, so it goes (solver.raster.fit.LINE_DROP)
    from solver.raster import fit

    img, _ = images.tee(width=width, angle=angle)
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))

    def on_stem(path: dict) -> int:
        p = np.array([q["position"] for q in path["points"]]) - 120.0 - OFFSET
        x, y = 120.0 + p[:, 0] * c + p[:, 1] * s, 120.0 - p[:, 0] * s + p[:, 1] * c  # in the T's frame
        side = np.abs(np.abs(x - 120.0) - width / 2) < 0.7
        return int((side & (y > 60 + width / 2 + 8) & (y < 200 - width / 2 - 8)).sum())

    (path,) = vectorize(img, VectorizeOptions(mode="outline"))["paths"]
    monkeypatch.setattr(fit, "LINE_DROP", False)
    (kept,) = vectorize(img, VectorizeOptions(mode="outline"))["paths"]
    for p in (path, kept):
        assert p["diagnostics"]["within_tolerance"], p["diagnostics"]
    assert on_stem(kept) >= 1 and on_stem(path) == 0, (on_stem(kept), on_stem(path))
    assert len(path["segments"]) < len(kept["segments"])
    assert path["diagnostics"]["mean_error"] <= fit.PRUNE_MEAN  # the drop's mean bound (tolerance 1 px)


def test_straight_stretches_end_at_a_corner_within_straight_corner_px():
    from solver.raster import fit

    # a piece from a corner at the origin: 4 px of rounding, a straight run along y = 0, a bend
    s = np.arange(0.0, 60.0, 0.5)
    rounding = np.column_stack([s[s < 4], 0.02 * (4 - s[s < 4]) ** 2])
    line = np.column_stack([s[(s >= 4) & (s < 40)], np.zeros(((s >= 4) & (s < 40)).sum())])
    a = np.radians(np.arange(1.0, 90.0, 1.5))
    bend = np.column_stack([40 + 10 * np.sin(a), 10 - 10 * np.cos(a)])
    pts = np.vstack([rounding, line, bend])
    n = len(pts)
    kept = {}
    for corners in (False, True):
        where = pts.copy()
        idx, straight = fit._straighten(pts, where, [0, n - 1], 0.5, corners=corners)
        assert straight[len(rounding) + 4 : len(rounding) + len(line) - 4].all()
        kept[corners] = idx
    inset = [i for i in kept[False] if 0 < i < len(rounding) + 6]
    assert len(inset) == 1  # without corners, the stretch's inset point 1 px inside its start
    assert [i for i in kept[True] if 0 < i < len(rounding) + 6] == []  # a corner: none beside it
    far = set(kept[False]) - set(inset)
    assert far and far == set(kept[True])  # the inset at the bend end stays either way


def test_simplify_keeps_the_guarantee_with_fewer_segments():
    from solver.raster import fit

    img = wobbly_shape()
    plain = vectorize(img, VectorizeOptions(mode="outline", tolerance=0.5))
    fewer = vectorize(img, VectorizeOptions(mode="outline", tolerance=0.5, simplify=True))
    assert fewer["segments"] < plain["segments"]
    (path,) = fewer["paths"]
    assert path["diagnostics"]["within_tolerance"] and path["diagnostics"]["max_error"] <= 0.5
    # pruning stops at the mean budget, and the polish brings the curve closer than before
    assert path["diagnostics"]["mean_error"] <= fit.PRUNE_MEAN * 0.5
    assert path["diagnostics"]["mean_error"] < plain["paths"][0]["diagnostics"]["mean_error"]
    # the polished positions are where the curve passes
    on = sample_segments(path["segments"], per=4001)
    d, _ = cKDTree(on).query(np.array([p["position"] for p in path["points"]]))
    assert d.max() < 1e-2, d.max()


class Ticks:
    """A clock that advances one second per reading: a time budget then counts readings."""

    now = 0.0

    def perf_counter(self) -> float:
        self.now += 1.0
        return self.now


def test_simplify_stops_at_its_time_budget_and_keeps_the_guarantee(monkeypatch):
    from solver.raster import fit, pipeline

    img = wobbly_shape()
    with monkeypatch.context() as m:  # the curve simplify starts from: the final nudges, not the final polish
        m.setattr(fit, "FINAL_POLISH_EVALS", 0)
        plain = vectorize(img, VectorizeOptions(mode="outline", tolerance=0.5))
    full = vectorize(img, VectorizeOptions(mode="outline", tolerance=0.5, simplify=True, simplify_budget=1e6))
    assert not full["simplify_stopped"] and not full["paths"][0]["diagnostics"]["simplify_stopped"]
    # no time at all: the curve as fitted, said so
    none = vectorize(img, VectorizeOptions(mode="outline", tolerance=0.5, simplify=True, simplify_budget=0.0))
    assert none["simplify_stopped"] and none["paths"][0]["diagnostics"]["simplify_stopped"]
    assert fit.SIMPLIFY_STOPPED in none["paths"][0]["diagnostics"]["notes"]
    assert none["svg"] == plain["svg"]

    ticks = Ticks()
    monkeypatch.setattr(fit, "time", ticks)
    monkeypatch.setattr(pipeline, "time", ticks)
    monkeypatch.setattr(fit, "PRUNE_CHUNK", 1)  # the compiled removals read the clock before each trial
    part = vectorize(img, VectorizeOptions(mode="outline", tolerance=0.5, simplify=True, simplify_budget=12.0))
    (path,) = part["paths"]
    assert part["simplify_stopped"] and path["diagnostics"]["simplify_stopped"]
    assert full["segments"] < part["segments"] < plain["segments"], (full["segments"], part["segments"])
    assert path["diagnostics"]["within_tolerance"] and path["diagnostics"]["max_error"] <= 0.5


def test_the_fit_stops_at_its_time_budget_and_says_whether_the_tolerance_holds(monkeypatch):
    """Past ``fit_budget`` no point is inserted: the answer is the fit through the points it had,
    flagged, its measured errors honest (here beyond the tolerance, and said so)."""
    from solver.raster import fit, pipeline

    img = wobbly_shape()
    opts = VectorizeOptions(mode="outline", tolerance=0.3)
    plain = vectorize(img, opts)
    (done,) = plain["paths"]
    assert done["diagnostics"]["within_tolerance"] and done["diagnostics"]["rounds"] > 2
    assert not plain["fit_stopped"] and not done["diagnostics"]["fit_stopped"]
    # a budget that is not reached changes nothing
    assert vectorize(img, dataclasses.replace(opts, fit_budget=1e6))["svg"] == plain["svg"]
    # no time at all: one fit through the detector's points, no insertion, no nudge
    none = vectorize(img, dataclasses.replace(opts, fit_budget=0.0))
    (path,) = none["paths"]
    diag = path["diagnostics"]
    assert none["fit_stopped"] and diag["fit_stopped"] and fit.FIT_STOPPED in diag["notes"]
    assert diag["rounds"] == 1 and not any(p["inserted"] for p in path["points"])
    assert not diag["within_tolerance"] and diag["max_error"] > 0.3
    assert none["segments"] < plain["segments"]
    # the reported error is the returned curve's: measured again here on its segments
    on = sample_segments(path["segments"], per=400)
    trace = pipeline.traces(img, opts)[1][0].points
    d, _ = cKDTree(on).query(trace)
    assert abs(d.max() - diag["max_error"]) < 0.02, (d.max(), diag["max_error"])

    ticks = Ticks()
    monkeypatch.setattr(fit, "time", ticks)
    monkeypatch.setattr(pipeline, "time", ticks)
    # the compiled κ loop checks the budget as a piece starts (its rounds take milliseconds):
    # this path's one piece starts within it and is refined to the end
    whole = vectorize(img, dataclasses.replace(opts, fit_budget=5.0))
    assert not whole["fit_stopped"] and whole["svg"] == plain["svg"]
    # the Python loop (the other families) checks it every round
    monkeypatch.setattr(fit, "COMPILED_KAPPA", False)
    part = vectorize(img, dataclasses.replace(opts, fit_budget=5.0))
    assert part["fit_stopped"] and part["paths"][0]["diagnostics"]["fit_stopped"]
    assert 1 < part["paths"][0]["diagnostics"]["rounds"] < done["diagnostics"]["rounds"]
    assert none["segments"] < part["segments"] < plain["segments"]


@pytest.mark.parametrize("simplify", [False, True])
def test_a_paths_iterations_are_the_steps_of_every_fit_made_for_it(monkeypatch, simplify):
    """diagnostics.iterations sums the solver steps of each refit, nudge, trial and settling fit.

    Counted on the Python loop's calls; the compiled κ loop (which makes its refits inside one
    compiled call) reports the same total."""
    import solver
    from solver import fitting
    from solver.raster import fit

    opts = VectorizeOptions(mode="outline", tolerance=0.5, simplify=simplify)
    compiled = vectorize(wobbly_shape(), opts)["paths"][0]["diagnostics"]["iterations"]
    monkeypatch.setattr(fit, "COMPILED_KAPPA", False)

    seen = [0]
    fast, full = fitting.refit_kappa, solver.fit

    def counted_refit(*args, **kwargs):
        got = fast(*args, **kwargs)
        seen[0] += got[2] if got is not None else 0
        return got

    def counted_fit(*args, **kwargs):
        curve = full(*args, **kwargs)
        seen[0] += curve.diagnostics.iterations
        return curve

    monkeypatch.setattr(fitting, "refit_kappa", counted_refit)
    monkeypatch.setattr(solver, "fit", counted_fit)
    res = vectorize(wobbly_shape(), opts)
    (path,) = res["paths"]
    assert path["diagnostics"]["iterations"] == seen[0] == compiled
    assert seen[0] > 20 * path["diagnostics"]["rounds"]  # many fits, not just the final one


def test_simplify_passes_again_while_the_polish_frees_more_points(monkeypatch):
    from solver.raster import fit

    img = wobbly_shape()
    opts = VectorizeOptions(mode="outline", simplify=True)
    again = vectorize(img, opts)["paths"][0]
    monkeypatch.setattr(fit, "PRUNE_PASSES", 1)
    once = vectorize(img, opts)["paths"][0]
    # the polished positions of one pass let the next remove points that failed before
    assert len(again["segments"]) < len(once["segments"])
    for path in (again, once):
        assert path["diagnostics"]["within_tolerance"] and path["diagnostics"]["max_error"] <= 1.0
        assert path["diagnostics"]["mean_error"] <= fit.PRUNE_MEAN * 1.0


def test_simplified_curves_stay_near_the_trace_both_ways(shared_dir):
    """The fit measures each traced sample's distance to the curve; a point polished off the
    trace makes the curve leave it there, which those distances do not see. With the polish
    held within reach of the trace, every part of a simplified curve away from the corner
    points is within tolerance of the trace too (the horse's came 1.07 px from it, session 17;
    simplify's passes drifted a junction-sketch point 4.3 px off before the polish was held)."""
    import cv2

    from solver.raster import pipeline

    for name in ("sk_horse", "syn_sketch_junctions"):
        gray = cv2.imread(str(shared_dir / "raster-samples" / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
        opts = VectorizeOptions(mode="outline", simplify=True)
        _, found = pipeline.traces(gray, opts)
        for tr in found:
            fp = pipeline._fit(tr.points, tr.closed, tr.width, opts, zone=tr.reach)
            assert fp is not None and fp.within_tolerance
            dense = np.vstack([c.evaluate(np.linspace(0.0, len(c.controls), 400 * len(c.controls)))
                               for c in fp.curves])  # fmt: skip
            # to the nearest traced sample (0.5 px apart: at most ~0.03 px more than to the trace)
            d, _ = cKDTree(tr.points).query(dense)
            corners = fp.position[[k == "corner" for k in fp.kind]]
            if len(corners):  # a corner point sits up to 2.5 px off the rounded trace
                d = d[cKDTree(corners).query(dense)[0] > 3.5]
            assert d.max(initial=0.0) <= opts.tolerance + 0.05, (name, d.max())


def test_classical_detector_finds_curvature_maxima_of_an_ellipse():
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    pts = np.column_stack([100 + 80 * np.cos(t), 100 + 30 * np.sin(t)])
    from solver.raster import polyline

    pts = polyline.resample(pts, True, 0.5)
    sal = salient.classical(pts, True, 0.5, 6.0, 0.5)
    found = pts[sal.index]
    assert len(found) == 2 and sal.kind == ["curvature-max", "curvature-max"]
    assert np.allclose(np.sort(np.abs(found[:, 0] - 100)), [80, 80], atol=1.0)


def test_an_empty_image_has_no_paths_and_a_valid_svg():
    res = vectorize(np.full((50, 80), 255, np.uint8))
    assert res["paths"] == [] and res["svg"].startswith("<svg") and 'viewBox="0 0 80 50"' in res["svg"]


def test_strokes_trace_as_open_centrelines_with_endpoints():
    img = images.polyline_stroke(200, [(20, 100), (180, 100)], 5)
    mask = binarize.binarize(img, 128)
    strokes = centerline.trace(mask, img, 127.5, 5.0)
    assert len(strokes) == 1 and not strokes[0].closed and strokes[0].ends == ("endpoint", "endpoint")


def _quad_kappa(c: np.ndarray, u: np.ndarray) -> np.ndarray:
    d1 = 2 * ((1 - u)[:, None] * (c[1] - c[0]) + u[:, None] * (c[2] - c[1]))
    d2 = 2 * (c[2] - 2 * c[1] + c[0])
    return np.abs(d1[:, 0] * d2[1] - d1[:, 1] * d2[0]) / np.hypot(d1[:, 0], d1[:, 1]) ** 3


def test_curvature_peak_says_whether_the_curve_peaks_at_each_point(shared_dir):
    import cv2

    horse = cv2.imread(str(shared_dir / "raster-samples" / "sk_horse.png"), cv2.IMREAD_GRAYSCALE)
    res = vectorize(horse, VectorizeOptions(mode="outline"))
    u = np.linspace(0.0, 1.0, 4001)
    seen = {True: 0, False: 0}
    for path in res["paths"]:
        quads = [np.asarray(s["points"], float) for s in path["segments"] if s["type"] == "quadratic"]
        ends = np.array([q[k] for q in quads for k in (0, 2)])
        for p in path["points"]:
            flag = p["curvature_peak"]
            if p["kind"] == "corner":
                assert flag is None
            if flag is None:
                continue
            seen[flag] += 1
            pos = np.asarray(p["position"])
            at_end = float(np.hypot(*(ends - pos).T).min())
            if not flag:
                assert at_end < 1e-6, at_end  # a boundary solution: the point is a segment's end
                continue
            # on a segment's inside, at that segment's largest |κ|
            best = min(quads, key=lambda q: float(np.hypot(*(sample_q(q, u) - pos).T).min()))
            j = int(np.argmin(np.hypot(*(sample_q(best, u) - pos).T)))
            assert 0 < j < len(u) - 1 and at_end > 1e-3
            k = _quad_kappa(best, u)
            assert k[j] >= k.max() * (1 - 1e-3), (k[j], k.max())
        assert path["diagnostics"]["points_without_peak"] == sum(
            q["curvature_peak"] is False for q in path["points"]
        )
    assert seen[True] > 0 and seen[False] > 0, seen  # the horse has both


def sample_q(c: np.ndarray, u: np.ndarray) -> np.ndarray:
    return (1 - u)[:, None] ** 2 * c[0] + 2 * (u * (1 - u))[:, None] * c[1] + u[:, None] ** 2 * c[2]


@pytest.mark.parametrize("family", ["epsilon", "rational"])
def test_other_families_vectorize_synthetic_sketches_within_tolerance(family):
    """Every family's fit of unseen synthetic sketches (outlines and strokes): each path
    converged and within tolerance. With ``rational`` at the rule's own tension these took
    13–35 s each (the refits crawl at the circle weight); at RATIONAL_TENSION well under one."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
    import synthetic

    for seed in (500_005, 500_020, 500_065):
        sketch = synthetic.make(seed)
        for mode in ("outline", "auto"):
            res = vectorize(sketch.image, VectorizeOptions(mode=mode, family=family))
            assert res["paths"] and not res["failed"], (seed, mode)
            for path in res["paths"]:
                d = path["diagnostics"]
                assert d["converged"] and d["within_tolerance"], (seed, mode, d["status"], d["max_error"])


@pytest.mark.parametrize("seed", range(12))
def test_a_components_skeleton_padded_is_the_skeleton_of_its_padded_box(seed):
    """The centreline trace reuses the skeleton computed to classify a component (on its tight
    box) for the box with a margin: thinning must not depend on ground added around it."""
    rng = np.random.default_rng(seed)
    h, w = (int(v) for v in rng.integers(12, 60, 2))
    yy, xx = np.mgrid[0:h, 0:w]
    mask = np.zeros((h, w), bool)
    for _ in range(int(rng.integers(1, 5))):  # random thick strokes and blobs
        x0, y0, x1, y1 = rng.uniform(0, [w, h, w, h])
        t = np.clip(
            ((xx - x0) * (x1 - x0) + (yy - y0) * (y1 - y0)) / max((x1 - x0) ** 2 + (y1 - y0) ** 2, 1e-9), 0, 1
        )
        mask |= np.hypot(xx - x0 - t * (x1 - x0), yy - y0 - t * (y1 - y0)) < rng.uniform(1.0, 6.0)
    ys, xs = np.nonzero(mask)
    if len(ys) == 0:
        pytest.skip("empty draw")
    box = mask[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    padded = np.pad(box, 2)
    expected = np.pad(binarize.skeleton(box), 2)
    assert binarize.skeleton(box).any()
    assert np.array_equal(binarize.skeleton(padded), expected)


def test_svg_of_trigonometric_fits_is_within_its_pixel_tolerance():
    """Segments without an SVG form go in as cubics within fit.SVG_SHARE × tolerance px (the
    export's relative default, meant for designers' points, split each traced trig segment
    into ~13 cubics); each path says how close (svg_error), 0 where the SVG is exact."""
    from solver.raster import fit

    gray = images.ring()
    for family, tolerance in (("epsilon-trig", 1.0), ("epsilon-trig", 0.4), ("kappa", 1.0)):
        res = vectorize(gray, VectorizeOptions(mode="outline", family=family, tolerance=tolerance))
        for p in res["paths"]:
            err = p["diagnostics"]["svg_error"]
            commands = len(re.findall(r"[LQCA] ", p["path"]))
            if family == "kappa":
                assert err == 0.0 and commands == len(p["segments"])
            else:
                assert 0.0 < err <= fit.SVG_SHARE * tolerance
                assert commands <= 2 * len(p["segments"]), (commands, len(p["segments"]))


def test_the_path_limit_counts_holes_and_strokes_not_only_components():
    """``max_paths`` bounds the traced paths too: one component with many holes (a 1-px
    checkerboard, specks kept: every white cell a hole) is refused before its outlines are refined, and
    below the limit every hole comes back as a path."""
    yy, xx = np.mgrid[0:30, 0:30]
    board = np.where((yy + xx) % 2 == 0, 0, 255).astype(np.uint8)
    board[0, :] = board[-1, :] = board[:, 0] = board[:, -1] = 0  # one frame: no cell on the border
    holes = int((board[1:-1, 1:-1] == 255).sum())
    with pytest.raises(ValueError, match=rf"the image has {holes + 1} outlines .* the limit is 100"):
        vectorize(board, VectorizeOptions(mode="outline", speckle=0, max_paths=100))
    res = vectorize(board, VectorizeOptions(mode="outline", speckle=0, max_paths=holes + 1))
    assert len(res["paths"]) == holes + 1 and sum(p["hole"] for p in res["paths"]) == holes


def test_trigonometric_refits_run_within_their_step_budget(monkeypatch):
    """``epsilon-trig`` solves of the fidelity loop get TRIG_MAX_ITERATIONS steps, not the
    solver's 5,000 (traced pieces that converge take at most ~300; the others had spent
    ~2 s each on the 5,000)."""
    from solver import fitting
    from solver.raster import fit, pipeline

    budgets: list[int] = []
    fast: list[int] = []  # the loop's fast path (fitting.refit_family)
    real, real_fast = fit.solver.fit, fitting.refit_family

    def recorded(*args, **kwargs):
        budgets.append(kwargs.get("max_iterations", 5000))
        return real(*args, **kwargs)

    def recorded_fast(points, closed, family, params, state, max_iterations=None, fallbacks=True):
        fast.append(5000 if max_iterations is None else max_iterations)
        return real_fast(points, closed, family, params, state, max_iterations, fallbacks)

    monkeypatch.setattr(fit.solver, "fit", recorded)
    monkeypatch.setattr(fitting, "refit_family", recorded_fast)
    img = images.filled_circle(120, (60.0, 60.0), 40.0)
    res = vectorize(img, VectorizeOptions(mode="outline", family="epsilon-trig", tolerance=0.5))
    assert res["paths"] and fast
    assert max(budgets + fast) <= pipeline.TRIG_MAX_ITERATIONS


def _filled(paths: list[dict], shape: tuple[int, int]) -> np.ndarray:
    """The pixel centres inside the outline paths (even-odd), as the SVG fills them."""
    from skimage.draw import polygon

    mask = np.zeros(shape, bool)
    for p in paths:
        ring = sample_segments(p["segments"], 16)
        rr, cc = polygon(ring[:, 1] - 0.5, ring[:, 0] - 0.5, shape=shape)
        part = np.zeros(shape, bool)
        part[rr, cc] = True
        mask ^= part
    return mask


@pytest.mark.parametrize("binary", [False, True])
def test_outlines_of_thin_glyphs_keep_their_ink(binary):
    """Glyphs with ~2 px strokes (``images.small_text``, anti-aliased or thresholded to two
    levels): each path is fitted to ``width_tolerance`` × its component's width (below the 1 px
    default; the outlines of ``auto`` mode as in outline mode, though ``auto`` measures the
    detectors' width on the skeleton) and is within it outside its corner zones, which are at
    most the width itself (``pipeline.CORNER_ZONE_WIDTH``), so that no path strays more than 2.5
    × its tolerance anywhere (corners may not move off their trace by more than half the width,
    ``CORNER_SHIFT_WIDTH``; with the 3 px zones and 2.5 px shifts of thick ink one of these
    two-level glyphs strayed 8.5 × its tolerance); and the filled outlines keep the ink: at most
    15% of the ink pixels (gray < 128) left out, at most 10% added (a boundary shifted by a few
    tenths of a pixel flips pixel centres along a whole 2 px stroke: measured here 12% / 7%
    anti-aliased, 8% / 6% two-level; before session 41's sub-pixel search from the ink side,
    its edge level between solid ink and bare ground, and the corner bounds, 18% / 7% and 20% /
    5%). With the 1 px tolerance alone (``width_tolerance`` 0) and the trace smoothed as thick
    ink is (0.8 / 1.5 px), far more is left out (20% / 32%): the fit may pass half a stroke
    inside, and smoothing shrinks turns a pixel or two across (by ~σ²/2r).
    """
    from solver.raster import pipeline

    img = images.small_text()
    if binary:
        img = np.where(img < 128, 0, 255).astype(np.uint8)
    ink = img < 128
    opts = VectorizeOptions(mode="outline")
    res = vectorize(img, opts)
    assert res["paths"] and not res["failed"]
    for p in res["paths"]:
        d = p["diagnostics"]
        assert d["tolerance"] < opts.tolerance
        assert d["tolerance"] == pytest.approx(opts.width_tolerance * _component_width(img, p), rel=1e-12)
        assert d["within_tolerance"], d  # max_error counts the corner zones too
        assert d["max_error"] <= 2.5 * d["tolerance"], d
    # auto mode (the default) bounds the glyphs it calls outlines (most of them) by the same width
    by_component = {p["component"]: p["diagnostics"]["tolerance"] for p in res["paths"]}
    auto = [p for p in vectorize(img, dataclasses.replace(opts, mode="auto"))["paths"] if p["kind"] == "outline"]
    assert len(auto) >= 0.7 * len(res["paths"])
    assert [p["diagnostics"]["tolerance"] for p in auto] == [by_component[p["component"]] for p in auto]
    filled = _filled(res["paths"], img.shape)
    assert (ink & ~filled).sum() <= 0.15 * ink.sum(), (ink & ~filled).sum() / ink.sum()
    assert (filled & ~ink).sum() <= 0.10 * ink.sum(), (filled & ~ink).sum() / ink.sum()

    old = dataclasses.replace(opts, width_tolerance=0.0)
    saved = pipeline.TRACE_SMOOTHING_WIDTH
    pipeline.TRACE_SMOOTHING_WIDTH = np.inf
    try:
        loose = vectorize(img, old)
    finally:
        pipeline.TRACE_SMOOTHING_WIDTH = saved
    assert all(p["diagnostics"]["tolerance"] == 1.0 for p in loose["paths"])
    assert (ink & ~_filled(loose["paths"], img.shape)).sum() >= (0.28 if binary else 0.17) * ink.sum()


def _component_width(img: np.ndarray, path: dict) -> float:
    """Outline mode's width of a path's ink component: 2 × its largest distance to the ground
    − 0.5 px, at most ``pipeline.OUTLINE_WIDTH_CAP``."""
    from solver.raster import pipeline

    comps = pipeline.components(img, VectorizeOptions(mode="outline"))
    dist = binarize.distance_map(comps.labels == path["component"])
    width = max(2.0 * float(dist.max()) - 0.5, 1.0)
    assert width == comps.width[path["component"]]
    return min(width, pipeline.OUTLINE_WIDTH_CAP)


def test_the_width_bound_of_the_tolerance_stops_at_its_floor():
    """``width_tolerance`` × the width bounds the tolerance, but never below 0.1 px (the API's
    least ``tolerance``; a smaller ``tolerance`` given to the library stands), and 0 turns it off."""
    from solver.raster.pipeline import WIDTH_TOLERANCE_FLOOR, path_tolerance

    opts = VectorizeOptions()
    assert path_tolerance(opts, 2.5) == pytest.approx(0.5)
    assert path_tolerance(opts, 10.0) == opts.tolerance == 1.0
    assert path_tolerance(opts, 1.0) == pytest.approx(0.2)  # the least width: 1 px
    assert WIDTH_TOLERANCE_FLOOR == 0.1
    assert path_tolerance(dataclasses.replace(opts, width_tolerance=0.01), 1.0) == WIDTH_TOLERANCE_FLOOR
    assert path_tolerance(dataclasses.replace(opts, tolerance=0.05, width_tolerance=0.01), 1.0) == 0.05
    assert path_tolerance(dataclasses.replace(opts, width_tolerance=0.0), 1.0) == 1.0


def test_flatten_evens_out_an_unevenly_lit_page():
    """Glyphs under light falling to 0.3 × across the page: with ``flatten`` the outlines keep
    the glyphs' ink (at most 15% of it left out, 15% added; gray < 128 of the evenly lit page),
    where one Otsu threshold over the unflattened page takes its dark side for ink (more than
    twice the ink added)."""
    even = images.small_text("kcurve traces the page", 0.8)
    ink = even < 128
    lit = images.unevenly_lit(even)
    flat = binarize.flatten(lit)
    ground = ~binarize.binarize(even, 250)
    assert flat[ground].min() >= 225 and lit[ground].min() < 80  # the ground made even
    got = vectorize(lit, VectorizeOptions(mode="outline", flatten=True))
    filled = _filled(got["paths"], even.shape)
    assert (ink & ~filled).sum() <= 0.15 * ink.sum(), (ink & ~filled).sum() / ink.sum()
    assert (filled & ~ink).sum() <= 0.15 * ink.sum(), (filled & ~ink).sum() / ink.sum()
    plain = _filled(vectorize(lit, VectorizeOptions(mode="outline"))["paths"], even.shape)
    assert (plain & ~ink).sum() > 2.0 * ink.sum()


def test_flatten_leaves_an_evenly_lit_drawing_as_it_was():
    """On an even ground ``flatten`` changes a ring 8 px wide by a gray level or two at most; a
    filled star wider than its square (its solid ink stays 0, its anti-aliased edge turns a
    little lighter) keeps its ten corners: the same paths either way."""
    star, _ = images.filled_star(300)
    ring = images.ring(200, (100, 100), 60, 8)
    assert np.abs(binarize.flatten(ring).astype(int) - ring).max() <= 2
    for img in (star, ring):
        a = vectorize(img, VectorizeOptions(mode="outline"))
        b = vectorize(img, VectorizeOptions(mode="outline", flatten=True))
        assert [p["hole"] for p in a["paths"]] == [p["hole"] for p in b["paths"]]
        assert [sum(q["kind"] == "corner" for q in p["points"]) for p in a["paths"]] == \
            [sum(q["kind"] == "corner" for q in p["points"]) for p in b["paths"]]  # fmt: skip
    assert sum(q["kind"] == "corner" for q in b["paths"][0]["points"]) == 0  # (the ring's)
    flat_star = vectorize(star, VectorizeOptions(mode="outline", flatten=True))
    assert sum(q["kind"] == "corner" for q in flat_star["paths"][0]["points"]) == 10


def _ink_gap(mask: np.ndarray, q: list[float]) -> float:
    """The distance (px, the larger of the two axes) from the point ``q`` to the nearest ink pixel's square."""
    rows, cols = np.nonzero(mask)
    dx = np.maximum(np.maximum(cols - q[0], 0.0), q[0] - (cols + 1))
    dy = np.maximum(np.maximum(rows - q[1], 0.0), q[1] - (rows + 1))
    return float(np.maximum(dx, dy).min())


def test_centreline_corners_stay_on_their_ink(monkeypatch):
    """Centrelines of thin glyphs: every corner lies within half a pixel of the glyph's ink. A
    corner moves from its skeleton sample to where its sides' lines meet, which at a sharp turn
    (the v's apex) is in the ink or at its tip, but in the bowl of a small e was 1.5 px below
    the glyph: such a corner stays at its skeleton sample; the others are where they were."""
    from solver.raster import pipeline

    img = images.small_text("kcurve trace", 0.8)
    opts = VectorizeOptions(mode="centerline")
    mask = pipeline.components(img, opts).mask

    def corners(res):
        return [q["position"] for p in res["paths"] for q in p["points"] if q["kind"] == "corner"]

    kept = corners(vectorize(img, opts))
    assert kept and all(_ink_gap(mask, q) <= 0.5 + 1e-9 for q in kept)
    monkeypatch.setattr(pipeline, "_on_ink", lambda ink, q: np.ones(len(q), dtype=bool))
    free = corners(vectorize(img, opts))
    off = [q for q in free if _ink_gap(mask, q) > 0.5 + 1e-9]
    assert len(off) >= 2  # the two e's
    assert all(q in kept for q in free if q not in off)
