"""Curve -> JSON-ready dict, the body of a ``POST /v1/curves`` response."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from solver.errors import NonFiniteResultError
from solver.export.svg import path_data_and_error, svg_document

if TYPE_CHECKING:
    from solver.curve import Curve, Diagnostics, Join, Peak, PointReport


def _peak(p: Peak) -> dict[str, Any]:
    return {"u": p.u, "location": list(p.location), "curvature": p.curvature, "point": p.point,
            "distance": p.distance}  # fmt: skip


def _join(j: Join) -> dict[str, Any]:
    return {"index": j.index, "location": list(j.location), "g1_angle": j.g1_angle,
            "curvature_before": j.curvature_before, "curvature_after": j.curvature_after,
            "mismatch": j.mismatch, "inflection": j.inflection, "straight": j.straight,
            "corner": j.corner}  # fmt: skip


def _point(r: PointReport) -> dict[str, Any]:
    return {"index": r.index, "segment": r.segment, "t": r.t, "curvature": r.curvature, "error": r.error,
            "local_max": r.local_max, "boundary": r.boundary, "merged_into": r.merged_into}  # fmt: skip


def check_finite(diag: dict[str, Any]) -> None:
    """Raise :class:`NonFiniteResultError` naming the first non-finite measured value.

    Encoders disagree on non-finite floats (the stdlib raises, orjson writes ``null``): none
    may reach an answer, so the measured diagnostics are checked here, once (the segments and
    the state come from solved unknowns that ``fit`` has checked already).
    """
    top = (
        "max_interpolation_error",
        "max_interpolation_error_relative",
        "max_g1_angle",
        "max_curvature_mismatch",
    )
    values = [diag[k] for k in top] + list(diag["residuals"].values())
    for p in diag["peaks"]:
        values += (p["u"], p["curvature"], p["distance"], *p["location"])
    for j in diag["joins"]:
        values += (j["g1_angle"], j["curvature_before"], j["curvature_after"], j["mismatch"], *j["location"])
    for r in diag["points"]:
        values += (r["t"], r["curvature"], r["error"])
    if all(map(math.isfinite, values)):
        return
    for key in top:
        if not math.isfinite(diag[key]):
            raise NonFiniteResultError(f"the measured {key} is not finite", field="points")
    raise NonFiniteResultError("a measured curvature, angle or distance is not finite", field="points")


def diagnostics_json(d: Diagnostics) -> dict[str, Any]:
    """The diagnostics as plain values (``dataclasses.asdict`` without its deep copies)."""
    return {
        "converged": d.converged, "status": d.status, "iterations": d.iterations,
        "plain_iterations": d.plain_iterations, "newton_iterations": d.newton_iterations,
        "residuals": dict(d.residuals), "max_interpolation_error": d.max_interpolation_error,
        "max_interpolation_error_relative": d.max_interpolation_error_relative,
        "max_g1_angle": d.max_g1_angle, "max_curvature_mismatch": d.max_curvature_mismatch,
        "inflections": list(d.inflections), "straight_joins": list(d.straight_joins),
        "boundary_points": list(d.boundary_points), "peaks": [_peak(p) for p in d.peaks],
        "off_point_peaks": [_peak(p) for p in d.off_point_peaks], "joins": [_join(j) for j in d.joins],
        "points": [_point(r) for r in d.points], "merged": list(d.merged), "warm_start": d.warm_start,
        "straight": d.straight, "notes": list(d.notes), "corners": list(d.corners),
        "tension_scale": d.tension_scale,
    }  # fmt: skip


def curve_to_json(curve: Curve, output: str = "native") -> dict[str, Any]:
    """Segments, SVG, diagnostics and state of ``curve`` as plain Python values.

    ``output="cubic"`` returns every segment as cubic Béziers (exact for lines, quadratics
    and cubics, within :mod:`solver.export.cubic`'s tolerance otherwise) and reports the
    achieved error in ``diagnostics.cubic_error`` (input units).
    """
    diag = diagnostics_json(curve.diagnostics)
    check_finite(diag)
    segments = curve.segments
    cubic = output == "cubic"
    converted = None
    if cubic:
        from solver.export.cubic import to_cubics

        converted = pieces, worst = to_cubics(curve)
        segments = [{"type": "cubic", "points": cb.tolist(), "segment": i}
                    for i, cubics in enumerate(pieces) for cb in cubics]  # fmt: skip
        diag["cubic_error"] = worst
    path, approx = path_data_and_error(curve, cubic_only=cubic, converted=converted)
    return {
        "family": curve.family,
        "closed": curve.closed,
        "segments": segments,
        "svg": {
            "path": path,
            "document": svg_document(curve, cubic_only=cubic, path=path),
            "max_error": approx,
        },
        "diagnostics": diag,
        "state": curve.state.to_json() if curve.state is not None else None,
    }
