"""Corner points: the curve restarts at a sharp point (G0 only), as in Illustrator's curvature tool.

A corner splits the input into pieces that run from corner to corner; each piece is fitted
as an open curve of the same family ending at the corners (so each is G2 inside, except at
inflections), and the pieces are joined into one :class:`solver.curve.Curve`. A closed
curve with corners is the cyclic chain of its pieces; with one corner, one open piece from
the corner around to itself. The diagnostics are measured again on the joined curve; the
joins at corners are reported with ``corner: true`` and left out of the G1 and G2 maxima.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from solver import bases
from solver.curve import Curve, Diagnostics
from solver.diagnostics import OFF_POINT_NOTE, measure_curve, off_point_notes
from solver.errors import InvalidOptionError
from solver.points import FloatArray
from solver.segments import SegmentSet

#: Family parameters that may be per point (sliced per piece).
PER_POINT = ("a", "weights", "tension")


def corner_indices(corners: Any, n: int, closed: bool) -> list[int]:
    """Validate the per-point ``corners`` flags; return the sorted indices that are corners.

    An open curve's two ends are sharp anyway; flags there are accepted and change nothing.
    """
    if not isinstance(corners, list | tuple | np.ndarray) or len(corners) != n:
        raise InvalidOptionError(f'option "corners" must be a list of {n} booleans, one per point',
                                 field="options.corners")  # fmt: skip
    out = []
    for i, flag in enumerate(corners):
        if not isinstance(flag, bool | np.bool_):
            raise InvalidOptionError('option "corners" must hold booleans', field=f"options.corners[{i}]")
        if flag and (closed or 0 < i < n - 1):
            out.append(i)
    return out


def pieces(n: int, closed: bool, corners: list[int]) -> list[list[int]]:
    """Input indices of each piece, in curve order (corners shared by neighbouring pieces)."""
    if not closed:
        cuts = [0, *corners, n - 1]
        return [list(range(cuts[j], cuts[j + 1] + 1)) for j in range(len(cuts) - 1)]
    out = []
    for j, start in enumerate(corners):
        end = corners[(j + 1) % len(corners)]
        if end <= start:
            end += n
        out.append([i % n for i in range(start, end + 1)])
    return out


def _slice(params: dict[str, Any], idx: list[int], n: int) -> dict[str, Any]:
    """Per-point parameters restricted to one piece (scalars and rule names pass through)."""
    out = {}
    for key, value in params.items():
        if key in PER_POINT and isinstance(value, list | tuple | np.ndarray) and len(value) == n:
            out[key] = [value[i] for i in idx]
        else:
            out[key] = value
    return out


def _straight_trig_parameters(t: FloatArray, a: float) -> FloatArray:
    """Trigonometric-basis parameters of points at fractions ``t`` along a straight segment.

    A straight piece is returned with c at the chord's middle; in the trigonometric basis its
    points then sit at fraction b₁/2 + b₂ (increasing from 0 to 1), which is inverted here.
    """
    out = np.empty(len(t))
    for i, target in enumerate(t):
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            b = bases.series_many(bases.TRIG, np.array([mid]), np.array([a]))[0]
            if 0.5 * b[1, 0] + b[2, 0] < target:
                lo = mid
            else:
                hi = mid
        out[i] = 0.5 * (lo + hi)
    return out


def fit_with_corners(
    points: FloatArray,
    closed: bool,
    family: str,
    corners: list[int],
    params: dict[str, Any],
    options: dict[str, Any],
) -> Curve:
    """Fit each piece between corners and join them (see the module notes)."""
    from solver.fitting import family_spec, fit

    n = len(points)
    spec = family_spec(family, n, params)
    parts = [
        fit(points[idx], False, family, **_slice(params, idx, n), **options)
        for idx in pieces(n, closed, corners)
    ]
    kinds: list[str] = []
    controls: list[FloatArray] = []
    shapes: list[float] = []
    basis = next((p.basis for p in parts if p.basis is not None), None)
    width = max(p.controls.shape[1] for p in parts)
    seg_of_point = np.zeros(n, dtype=np.int64)
    t_of_point = np.zeros(n)
    corner_joins = []
    offset = 0
    for j, (idx, part) in enumerate(zip(pieces(n, closed, corners), parts, strict=True)):
        t_part = part.t_of_point.copy()
        last = len(idx) - 1
        for k, kind in enumerate(part.kinds):
            ctrl = part.controls[k]
            if part.basis is None and basis is not None:
                # a straight piece among rational / trigonometric segments: the same image;
                # in the trigonometric basis its points' parameters follow that basis
                shape = 1.0 if basis == bases.RATIONAL else float(spec.shape[idx[min(k + 1, last)]])
                if basis == bases.TRIG:
                    mine = part.segment_of_point == k
                    t_part[mine] = _straight_trig_parameters(part.t_of_point[mine], shape)
            else:
                shape = float(part.shapes[k]) if part.shapes is not None else 1.0
            if ctrl.shape[0] < width:  # degree elevation to cubic, exact
                ctrl = np.array([ctrl[0], ctrl[0] + 2 / 3 * (ctrl[1] - ctrl[0]), ctrl[2] + 2 / 3 * (ctrl[1] - ctrl[2]),
                                 ctrl[2]])  # fmt: skip
            controls.append(ctrl)
            kinds.append(kind)
            shapes.append(shape)
        for local, i in enumerate(idx):
            if local == last and j < len(parts) - 1:
                continue  # a corner belongs to the piece it starts
            if local == last and closed:
                continue  # the closing corner is the first piece's start
            seg_of_point[i] = offset + part.segment_of_point[local]
            t_of_point[i] = t_part[local]
        offset += len(part.kinds)
        corner_joins.append(offset - 1)
    if not closed:
        corner_joins = corner_joins[:-1]
    ctrl_all = np.array(controls)
    shape_arr = np.array(shapes)
    ss = SegmentSet(ctrl_all, basis, shape_arr if basis is not None else None)
    ds = [p.diagnostics for p in parts]
    spans = pieces(n, closed, corners)
    boundary = frozenset(int(idx[b]) for idx, d in zip(spans, ds, strict=True) for b in d.boundary_points)
    measured = measure_curve(ss, closed, points, seg_of_point, t_of_point, int(options.get("samples", 64)),
                             float(options.get("peak_tolerance", 1e-6)), corner_joins=frozenset(corner_joins),
                             boundary=boundary)  # fmt: skip
    notes = [f"corners at input points {corners}: the curve restarts there (G0)"]
    for j, d in enumerate(ds):
        notes.extend(f"piece {j}: {note}" for note in d.notes if OFF_POINT_NOTE not in note)
    notes.extend(off_point_notes(measured["peaks"]))  # type: ignore[arg-type]
    status = next((d.status for d in ds if d.status != "converged"), "converged")
    diagnostics = Diagnostics(
        converged=status == "converged",
        status=status,
        iterations=sum(d.iterations for d in ds),
        plain_iterations=sum(d.plain_iterations for d in ds),
        newton_iterations=sum(d.newton_iterations for d in ds),
        # every piece's keys (a straight Hermite piece has no span residual of its own)
        residuals={key: max(d.residuals[key] for d in ds if key in d.residuals)
                   for key in dict.fromkeys(k for d in ds for k in d.residuals)},  # fmt: skip
        merged=sorted({int(idx[m]) for idx, d in zip(spans, ds, strict=True) for m in d.merged}),
        warm_start="ignored: warm starts are per piece and not kept for curves with corners",
        straight=all(d.straight for d in ds),
        notes=notes,
        corners=list(corners),
        tension_scale=max(d.tension_scale for d in ds),
        **measured,  # type: ignore[arg-type]
    )
    return Curve(ctrl_all, tuple(kinds), closed, family, points, seg_of_point, t_of_point, diagnostics, None,
                 basis, shape_arr)  # fmt: skip
