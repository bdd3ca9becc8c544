"""Curve -> SVG path data and document (absolute commands, coordinates as given, y down)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from solver.curve import Curve

#: Margin around the curve's control-point box in the document's viewBox, as a fraction.
MARGIN = 0.05


def number(v: float) -> str:
    """Shortest decimal that reads back as the same float64 (so the SVG is exact)."""
    r = repr(float(v))
    return r[:-2] if r.endswith(".0") else r


def path_data(curve: Curve) -> str:
    """``d`` attribute: ``M`` then one ``Q`` (quadratic) or ``L`` (line) per segment, ``Z`` if closed."""
    c = curve.controls
    parts = [f"M {number(c[0, 0, 0])} {number(c[0, 0, 1])}"]
    for kind, seg in zip(curve.kinds, c, strict=True):
        end = f"{number(seg[-1, 0])} {number(seg[-1, 1])}"
        if kind == "line":
            parts.append(f"L {end}")
        else:
            parts.append(f"Q {number(seg[1, 0])} {number(seg[1, 1])} {end}")
    if curve.closed:
        parts.append("Z")
    return " ".join(parts)


def svg_document(curve: Curve, stroke_width: float | None = None) -> str:
    """A standalone SVG document drawing the curve (stroked, unfilled) in input coordinates."""
    flat = curve.controls.reshape(-1, 2)
    lo = flat.min(axis=0)
    hi = flat.max(axis=0)
    size = float(np.max(hi - lo)) or 1.0
    pad = MARGIN * size
    x, y = lo - pad
    w, h = (hi - lo) + 2 * pad
    sw = stroke_width if stroke_width is not None else size / 200.0
    return (
        '<svg xmlns="http://www.w3.org/2000/svg" '
        f'viewBox="{number(x)} {number(y)} {number(w)} {number(h)}">'
        f'<path d="{path_data(curve)}" fill="none" stroke="black" stroke-width="{number(sw)}"/>'
        "</svg>"
    )
