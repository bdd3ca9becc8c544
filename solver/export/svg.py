"""Curve -> SVG path data and document (absolute commands, coordinates as given, y down)."""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import orjson

from solver.points import FloatArray

if TYPE_CHECKING:
    from solver.curve import Curve

#: Margin around the curve's control-point box in the document's viewBox, as a fraction.
MARGIN = 0.05


#: A float ending ".0" in the encoder's text: SVG writes integers bare.
_TRAILING_ZERO = re.compile(r"\.0(?=,|$)")


def numbers(values: npt.ArrayLike) -> list[str]:
    """Shortest decimals that read back as the same float64s (so the SVG is exact).

    orjson's shortest round-trip formatting (exponents as ``1e-7``, valid SVG numbers), one
    call for all of them: ``repr`` float by float cost ~0.7 µs each, most of a 20-segment path.
    """
    flat = np.ravel(np.asarray(values, dtype=np.float64))
    if flat.size == 0:
        return []
    text = orjson.dumps(flat, option=orjson.OPT_SERIALIZE_NUMPY).decode()[1:-1]
    return _TRAILING_ZERO.sub("", text).split(",")


def number(v: float) -> str:
    """One value as :func:`numbers` writes it."""
    return numbers([v])[0]


def elliptical_arc(
    q0: FloatArray, c: FloatArray, q2: FloatArray, w: float
) -> tuple[float, float, float, int, int]:
    """SVG arc parameters (rx, ry, rotation in degrees, large-arc, sweep) of a rational segment.

    The segment (q0, c, q2) with weight 0 < w < 1 is exactly an arc of an ellipse.

    With M = (q0 + q2)/2 the centre is (M − w²c)/(1 − w²), the shoulder point
    S = (M + w·c)/(1 + w) ends one conjugate semi-diameter u = S − centre, and the other is
    v = (q2 − q0)/(2√(1 − w²)); the axes are the singular vectors of [u v]. A segment with
    w > 0 is less than half the ellipse, so large-arc is 0; the sweep follows the turn.
    """
    mid = 0.5 * (q0 + q2)
    centre = (mid - w * w * c) / (1.0 - w * w)
    u = (mid + w * c) / (1.0 + w) - centre
    v = (q2 - q0) / (2.0 * np.sqrt(1.0 - w * w))
    left, radii, _ = np.linalg.svd(np.column_stack([u, v]))
    angle = float(np.degrees(np.arctan2(left[1, 0], left[0, 0])))
    turn = (c[0] - q0[0]) * (q2[1] - c[1]) - (c[1] - q0[1]) * (q2[0] - c[0])
    return float(radii[0]), float(radii[1]), angle, 0, 1 if turn > 0 else 0


def path_data(curve: Curve, cubic_only: bool = False, tolerance: float | None = None) -> str:
    """``d`` attribute: ``M``, one command per segment, ``Z`` if closed.

    Per segment: ``L`` (line), ``Q`` (quadratic, rational w = 1), ``C`` (cubic), ``A``
    (rational w < 1, exact), or cubics within ``tolerance`` (input units; by default that
    of :mod:`solver.export.cubic`, relative to the curve's size) of the segment (rational
    w > 1, trigonometric). With ``cubic_only`` every segment is written as ``C``.
    """
    return path_data_and_error(curve, cubic_only, tolerance)[0]


def path_data_and_error(
    curve: Curve, cubic_only: bool = False, tolerance: float | None = None,
    converted: tuple[list[list[FloatArray]], float] | None = None,
) -> tuple[str, float]:  # fmt: skip
    """:func:`path_data`, and the largest distance between its cubics and their segments.

    0 where the path is exact; one conversion of each segment gives both. ``converted``:
    with ``cubic_only``, :func:`solver.export.cubic.to_cubics` of the curve when the caller
    has it already (the segments are not converted again).
    """
    from solver.export.cubic import default_tolerance, segment_cubics

    c = curve.controls
    text = numbers(c)
    pairs = [f"{x} {y}" for x, y in zip(text[0::2], text[1::2], strict=True)]
    per = c.shape[1]
    plain = [pairs[i : i + per] for i in range(0, len(pairs), per)]
    weights = curve.shapes.tolist() if curve.shapes is not None else None
    parts = [f"M {plain[0][0]}"]
    tol = tolerance
    worst = 0.0
    for i, (kind, seg) in enumerate(zip(curve.kinds, c, strict=True)):
        end = plain[i][-1]
        w = float(weights[i]) if weights is not None else 1.0
        if kind == "line" and not cubic_only:
            parts.append(f"L {end}")
        elif (kind == "quadratic" or (kind == "rational" and w == 1.0)) and not cubic_only:
            parts.append(f"Q {plain[i][1]} {end}")
        elif kind == "cubic" and not cubic_only:
            parts.append(f"C {plain[i][1]} {plain[i][2]} {end}")
        elif kind == "rational" and w < 1.0 and not cubic_only:
            rx, ry, rot, large, sweep = elliptical_arc(seg[0], seg[1], seg[2], w)
            arc = numbers([rx, ry, rot])
            parts.append(f"A {arc[0]} {arc[1]} {arc[2]} {large} {sweep} {end}")
        else:
            if converted is not None and cubic_only:
                cubics, err = converted[0][i], converted[1]
            else:
                if tol is None:
                    tol = default_tolerance(curve)
                cubics, err = segment_cubics(curve, i, tol)
            worst = max(worst, err)  # 0 for the polynomials that cubic_only sends here
            for cb in cubics:
                xy = numbers(cb[1:])
                parts.append("C " + " ".join(f"{xy[j]} {xy[j + 1]}" for j in range(0, len(xy), 2)))
    if curve.closed:
        parts.append("Z")
    return " ".join(parts), worst


def svg_document(
    curve: Curve, stroke_width: float | None = None, cubic_only: bool = False, path: str | None = None
) -> str:
    """A standalone SVG document drawing the curve (stroked, unfilled) in input coordinates.

    ``path``: the curve's :func:`path_data` when the caller has it already.
    """
    flat = curve.controls.reshape(-1, 2)
    lo = flat.min(axis=0)
    hi = flat.max(axis=0)
    size = float(np.max(hi - lo)) or 1.0
    pad = MARGIN * size
    x, y = lo - pad
    w, h = (hi - lo) + 2 * pad
    sw = stroke_width if stroke_width is not None else size / 200.0
    box = numbers([x, y, w, h, sw])
    return (
        '<svg xmlns="http://www.w3.org/2000/svg" '
        f'viewBox="{box[0]} {box[1]} {box[2]} {box[3]}">'
        f'<path d="{path if path is not None else path_data(curve, cubic_only)}" fill="none" stroke="black" stroke-width="{box[4]}"/>'
        "</svg>"
    )
