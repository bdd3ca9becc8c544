"""Curve -> JSON-ready dict, the body of a ``POST /v1/curves`` response."""

from __future__ import annotations

from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from solver.export.svg import approximation_error, path_data, svg_document

if TYPE_CHECKING:
    from solver.curve import Curve


def curve_to_json(curve: Curve, output: str = "native") -> dict[str, Any]:
    """Segments, SVG, diagnostics and state of ``curve`` as plain Python values.

    ``output="cubic"`` returns every segment as cubic Béziers (exact for lines, quadratics
    and cubics, within :mod:`solver.export.cubic`'s tolerance otherwise) and reports the
    achieved error in ``diagnostics.cubic_error`` (input units).
    """
    diag = asdict(curve.diagnostics)
    for peak in diag["peaks"] + diag["off_point_peaks"]:
        peak["location"] = list(peak["location"])
    for join in diag["joins"]:
        join["location"] = list(join["location"])
    segments = curve.segments
    cubic = output == "cubic"
    if cubic:
        from solver.export.cubic import to_cubics

        pieces, worst = to_cubics(curve)
        segments = [{"type": "cubic", "points": cb.tolist(), "segment": i}
                    for i, cubics in enumerate(pieces) for cb in cubics]  # fmt: skip
        diag["cubic_error"] = worst
    return {
        "family": curve.family,
        "closed": curve.closed,
        "segments": segments,
        "svg": {
            "path": path_data(curve, cubic_only=cubic),
            "document": svg_document(curve, cubic_only=cubic),
            "max_error": approximation_error(curve, cubic_only=cubic),
        },
        "diagnostics": diag,
        "state": curve.state.to_json() if curve.state is not None else None,
    }
