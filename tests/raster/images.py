"""Generated test images with known answers (drawn with OpenCV at 8x and downsampled: anti-aliased)."""

from __future__ import annotations

import cv2
import numpy as np

SS = 8


def _canvas(size: int) -> np.ndarray:
    return np.full((size * SS, size * SS), 255, np.uint8)


def _down(img: np.ndarray, size: int) -> np.ndarray:
    return cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)


def filled_circle(
    size: int = 200, centre: tuple[float, float] = (100.0, 100.0), radius: float = 60.0
) -> np.ndarray:
    """A filled black disc; the true boundary is the circle (pixel-edge coordinates)."""
    img = _canvas(size)
    c = (int(round(centre[0] * SS)), int(round(centre[1] * SS)))
    cv2.circle(img, c, int(round(radius * SS)), 0, -1, cv2.LINE_8)
    return _down(img, size)


def star_points(centre=(150.0, 150.0), outer=110.0, inner=45.0, tips=5) -> np.ndarray:
    ang = -np.pi / 2 + np.arange(2 * tips) * np.pi / tips
    r = np.where(np.arange(2 * tips) % 2 == 0, outer, inner)
    return np.column_stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)])


def filled_star(size: int = 300, **kw) -> tuple[np.ndarray, np.ndarray]:
    """A filled star and its 2 * tips corners."""
    pts = star_points(**kw)
    img = _canvas(size)
    cv2.fillPoly(img, [np.round(pts * SS).astype(np.int32)], 0, cv2.LINE_8)
    return _down(img, size), pts


def filled_polygon(size: tuple[int, int], pts: np.ndarray) -> np.ndarray:
    """A filled black polygon on a ``size`` = (width, height) canvas; its vertices are ``pts``."""
    w, h = size
    img = np.full((h * SS, w * SS), 255, np.uint8)
    cv2.fillPoly(img, [np.round(np.asarray(pts) * SS).astype(np.int32)], 0, cv2.LINE_8)
    return cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)


def rounded_rectangle(
    size: int, w: float, h: float, radius: float, degrees: float = 0.0, arc: int = 64
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """A filled ``w`` × ``h`` rectangle with corners of ``radius`` px, turned by ``degrees`` about the
    canvas centre; and its boundary (each corner's arc in ``arc`` points, OpenCV's pixel-index convention)."""
    pts = []
    for sx, sy, start in ((1, 1, 0.0), (-1, 1, 90.0), (-1, -1, 180.0), (1, -1, 270.0)):
        cx, cy = sx * (w / 2 - radius), sy * (h / 2 - radius)
        for t in np.radians(start + np.linspace(0.0, 90.0, arc if radius > 0 else 1)):
            pts.append((cx + radius * np.cos(t), cy + radius * np.sin(t)))
    a = np.radians(degrees)
    turn = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    boundary = np.asarray(pts) @ turn.T + size / 2.0
    return filled_polygon((size, size), boundary), boundary


def crescent(
    size: int = 140, outer: float = 40.0, inner: float = 35.0, offset: float = 20.0, degrees: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """A filled disc of radius ``outer`` at the canvas centre less a disc of radius ``inner`` whose
    centre is ``offset`` px away at ``degrees``; and the crescent's two cusps (OpenCV's pixel-index
    convention)."""
    c = np.array([size / 2.0, size / 2.0])
    a = np.radians(degrees)
    axis, across = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    img = _canvas(size)
    cv2.circle(img, tuple(int(v) for v in np.round(c * SS)), int(round(outer * SS)), 0, -1, cv2.LINE_8)
    cv2.circle(img, tuple(int(v) for v in np.round((c + offset * axis) * SS)), int(round(inner * SS)), 255, -1,
               cv2.LINE_8)  # fmt: skip
    along = (outer**2 - inner**2 + offset**2) / (2.0 * offset)  # the circles meet there along the axis
    half = float(np.sqrt(outer**2 - along**2))
    return _down(img, size), np.array([c + along * axis + half * across, c + along * axis - half * across])


#: Block letters and bars (vertices in px, x right, y down): square ends, concave and convex
#: right angles 14–20 px apart, the shapes of a sans-serif glyph's stems and feet.
BLOCK_SHAPES = {
    "L": [(20, 20), (38, 20), (38, 86), (76, 86), (76, 104), (20, 104)],
    "T": [(14, 20), (100, 20), (100, 38), (66, 38), (66, 104), (48, 104), (48, 38), (14, 38)],
    "E": [(20, 20), (80, 20), (80, 36), (36, 36), (36, 54), (70, 54), (70, 70), (36, 70), (36, 88), (80, 88),
          (80, 104), (20, 104)],
    "bar": [(14, 50), (106, 50), (106, 66), (14, 66)],
}


def ring(size: int = 200, centre=(100.0, 100.0), radius: float = 60.0, width: float = 8.0) -> np.ndarray:
    """A stroked circle (annulus) of the given width; its centreline is the circle."""
    img = _canvas(size)
    c = (int(round(centre[0] * SS)), int(round(centre[1] * SS)))
    cv2.circle(img, c, int(round((radius + width / 2) * SS)), 0, -1, cv2.LINE_8)
    cv2.circle(img, c, int(round((radius - width / 2) * SS)), 255, -1, cv2.LINE_8)
    return _down(img, size)


def polyline_stroke(size: int, pts: list[tuple[float, float]], width: float) -> np.ndarray:
    """A stroked open polyline (round caps)."""
    img = _canvas(size)
    p = np.round(np.asarray(pts) * SS).astype(np.int32)
    cv2.polylines(img, [p], False, 0, int(round(width * SS)), cv2.LINE_8)
    for q in p:
        cv2.circle(img, tuple(int(v) for v in q), int(round(width * SS / 2)), 0, -1)
    return _down(img, size)


def png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", img)
    assert ok
    return buf.tobytes()


def stadium(size: int = 200, a=(40.0, 100.0), b=(160.0, 100.0), width: float = 12.0) -> np.ndarray:
    """A thick straight stroke with round caps (a stadium): straight sides ``width`` apart."""
    img = _canvas(size)
    pa = (int(round(a[0] * SS)), int(round(a[1] * SS)))
    pb = (int(round(b[0] * SS)), int(round(b[1] * SS)))
    cv2.line(img, pa, pb, 0, int(round(width * SS)), cv2.LINE_8)
    return _down(img, size)


def tee(size: int = 240, width: float = 10.0, angle: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A T of two strokes (round-ended lines: a bar y = 60 for 40 ≤ x ≤ 200, a stem x = 120 down
    to y = 200) turned by ``angle`` degrees about (120, 120); and its two junction corners
    (where the stem's sides meet the bar's lower side), in pixel-edge coordinates."""
    img = _canvas(size)
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))

    def at(x: float, y: float) -> np.ndarray:
        return np.array([120 + (x - 120) * c - (y - 120) * s, 120 + (x - 120) * s + (y - 120) * c])

    def px(p: np.ndarray) -> tuple[int, int]:
        return int(round(p[0] * SS)), int(round(p[1] * SS))

    thick = int(round(width * SS))
    cv2.line(img, px(at(40, 60)), px(at(200, 60)), 0, thick, cv2.LINE_8)
    cv2.line(img, px(at(120, 60)), px(at(120, 200)), 0, thick, cv2.LINE_8)
    corners = np.array([at(120 - width / 2, 60 + width / 2), at(120 + width / 2, 60 + width / 2)]) + 1.0 / 16.0
    return _down(img, size), corners


def small_text(text: str = "kcurve trace", scale: float = 0.6) -> np.ndarray:
    """A line of small anti-aliased glyphs (cv2.putText, Hershey simplex): strokes ~2 px wide."""
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    img = np.full((h + base + 12, w + 12), 255, np.uint8)
    cv2.putText(img, text, (6, h + 6), cv2.FONT_HERSHEY_SIMPLEX, scale, 0, 1, cv2.LINE_AA)
    return img


def unevenly_lit(gray: np.ndarray, darkest: float = 0.3) -> np.ndarray:
    """``gray`` photographed under light falling off from the right edge to ``darkest`` × at the
    left and from the top to the bottom (each pixel's gray times the light there)."""
    h, w = gray.shape
    x = np.linspace(darkest, 1.0, w)[None, :]
    y = np.linspace(1.0, 0.8, h)[:, None]
    return np.asarray(np.clip(np.rint(gray.astype(float) * x * y), 0, 255), dtype=np.uint8)
