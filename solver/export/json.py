"""Curve -> JSON-ready dict, the body of a ``POST /v1/curves`` response."""

from __future__ import annotations

from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from solver.export.svg import path_data, svg_document

if TYPE_CHECKING:
    from solver.curve import Curve


def curve_to_json(curve: Curve) -> dict[str, Any]:
    """Segments, SVG, diagnostics and state of ``curve`` as plain Python values."""
    diag = asdict(curve.diagnostics)
    for peak in diag["peaks"] + diag["off_point_peaks"]:
        peak["location"] = list(peak["location"])
    for join in diag["joins"]:
        join["location"] = list(join["location"])
    return {
        "family": curve.family,
        "closed": curve.closed,
        "segments": curve.segments,
        "svg": {"path": path_data(curve), "document": svg_document(curve)},
        "diagnostics": diag,
        "state": curve.state.to_json() if curve.state is not None else None,
    }
