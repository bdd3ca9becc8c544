"""Centrelines of strokes: skeleton graph, spur pruning, pairing at junctions, rings.

1. ``skimage.morphology.skeletonize`` thins the stroke to one pixel. Its pixels become a
   graph with 8-neighbour links, minus the diagonal links that a 4-neighbour path already
   covers (so a staircase is a chain, not a string of triangles).
2. Nodes are pixels whose degree is not 2 (ends, junctions; touching junction pixels are
   one node); edges are the chains between them; chains with no node are rings.
3. Spurs (an edge to an end node, shorter than ``spur`` × the stroke width) are removed
   until none is left; a junction left with two edges joins them, and where they turn by
   ``SPUR_CORNER`` or more the spur ran into the tip of a corner: the stroke's sides are
   extended there until they meet (the skeleton of a thick corner bends away from its tip).
4. At each junction, edges are paired by tangent continuity (the pair closest to going
   straight on, within ``PAIR_ANGLE``): an X is two strokes passing through; at a T the
   bar passes and the stem ends on it (at the junction point).
5. Each stroke's pixels move to the middle of the stroke (halfway between the two edge
   crossings of the gray image along the normal), points within a stroke width of a
   junction are dropped (the skeleton bends there), then the stroke is resampled and smoothed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from solver.points import FloatArray
from solver.raster import binarize, polyline
from solver.raster.binarize import Mask
from solver.raster.outline import gray_at

#: Largest bend (degrees) between two edges that a junction pairs as one stroke.
PAIR_ANGLE = 45.0
#: Where a pruned spur leaves two edges turning by at least this (degrees), the spur ran
#: into the tip of a corner of a thick stroke, whose skeleton bends away from the tip.
SPUR_CORNER = 40.0
#: A longer spur (up to TIP_SPUR widths: an acute corner's tip) is pruned too when it runs
#: into the corner the other two edges make (within 30° of their outer bisector).
TIP_SPUR = 4.0
SPACING = 0.5

_OFFSETS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


@dataclass(slots=True)
class Stroke:
    """A traced stroke: sub-pixel centreline samples, closed flag, width, end kinds."""

    points: FloatArray
    closed: bool
    width: float
    ends: tuple[str, str] = ("endpoint", "endpoint")
    junctions: list[tuple[float, float]] = field(default_factory=list)


@dataclass(slots=True)
class _Graph:
    adj: dict[int, list[int]]
    shape: tuple[int, int]


def _graph(skel: Mask) -> _Graph:
    h, w = skel.shape
    ys, xs = np.nonzero(skel)
    on = set((ys * w + xs).tolist())
    adj: dict[int, list[int]] = {}
    for y, x in zip(ys.tolist(), xs.tolist(), strict=True):
        me = y * w + x
        nb = []
        for dy, dx in _OFFSETS:
            yy, xx = y + dy, x + dx
            if not (0 <= yy < h and 0 <= xx < w) or yy * w + xx not in on:
                continue
            if dy and dx and ((y * w + xx) in on or (yy * w + x) in on):
                continue  # a 4-path covers this diagonal
            nb.append(yy * w + xx)
        adj[me] = nb
    return _Graph(adj, (h, w))


def _xy(g: _Graph, pix: list[int]) -> FloatArray:
    w = g.shape[1]
    arr = np.asarray(pix, np.int64)
    return np.column_stack([arr % w + 0.5, arr // w + 0.5]).astype(np.float64)


def _edges(g: _Graph) -> tuple[list[list[int]], dict[int, int], list[list[int]]]:
    """Edges (pixel chains from node pixel to node pixel), node id per node pixel, rings."""
    node_pix = [p for p, nb in g.adj.items() if len(nb) != 2]
    node_id: dict[int, int] = {}
    nid = 0
    for p in node_pix:
        if p in node_id:
            continue
        stack = [p]
        node_id[p] = nid
        while stack:
            q = stack.pop()
            for r in g.adj[q]:
                if len(g.adj[r]) != 2 and r not in node_id:
                    node_id[r] = nid
                    stack.append(r)
        nid += 1
    seen: set[tuple[int, int]] = set()
    edges: list[list[int]] = []
    visited: set[int] = set()
    for p in node_pix:
        for r in g.adj[p]:
            if r in node_id and node_id[r] == node_id[p]:
                continue
            if (p, r) in seen:
                continue
            chain = [p, r]
            prev, cur = p, r
            while cur not in node_id:
                visited.add(cur)
                nxt = [q for q in g.adj[cur] if q != prev]
                if not nxt:
                    break
                prev, cur = cur, nxt[0]
                chain.append(cur)
            seen.add((chain[-1], chain[-2]))
            seen.add((p, r))
            edges.append(chain)
    rings: list[list[int]] = []
    for p, nb in g.adj.items():
        if p in node_id or p in visited or len(nb) != 2:
            continue
        ring = [p]
        visited.add(p)
        prev, cur = p, nb[0]
        while cur != p and cur not in visited:
            visited.add(cur)
            ring.append(cur)
            nxt = [q for q in g.adj[cur] if q != prev]
            if not nxt:
                break
            prev, cur = cur, nxt[0]
        if len(ring) >= 8:
            rings.append(ring)
    return edges, node_id, rings


def _direction(pts: FloatArray, skip: float, reach: float) -> npt.NDArray[np.float64]:
    """Unit direction leaving the start of ``pts``, from arc ``skip`` to ``reach``."""
    s = polyline.arc_length(pts, False)
    a = pts[int(np.searchsorted(s, min(skip, s[-1] * 0.3)))]
    b = pts[min(int(np.searchsorted(s, reach)), len(pts) - 1)]
    d = b - a
    norm = float(np.hypot(*d))
    return np.asarray(d / norm if norm > 0 else d, dtype=np.float64)


def _centre(
    pts: FloatArray, grayf: npt.NDArray[np.float32], level: float, half: float
) -> tuple[FloatArray, FloatArray]:
    """Move samples to halfway between the stroke's two edges along the normal; widths."""
    if len(pts) < 3:
        return pts, np.full(len(pts), np.nan)
    d1 = polyline.first_derivative(pts, False, 2.0)
    norm = np.maximum(np.hypot(d1[:, 0], d1[:, 1]), 1e-12)[:, None]
    normal = np.column_stack([-d1[:, 1], d1[:, 0]]) / norm
    steps = np.arange(0.0, half + 0.05, 0.1)
    widths = np.full(len(pts), np.nan)
    out = pts.copy()
    edge = []
    for sign in (1.0, -1.0):
        probe = pts[:, None, :] + sign * steps[None, :, None] * normal[:, None, :]
        v = gray_at(grayf, probe) - level  # negative on ink
        outside = v >= 0
        k = np.argmax(outside, axis=1)
        ok = outside[np.arange(len(pts)), k] & (k > 0)
        v0 = v[np.arange(len(pts)), np.maximum(k - 1, 0)]
        v1 = v[np.arange(len(pts)), k]
        frac = np.where(ok, -v0 / np.where(v1 != v0, v1 - v0, 1.0), 0.0)
        dist = np.where(ok, steps[np.maximum(k - 1, 0)] + frac * 0.1, np.nan)
        edge.append(dist)
    both = np.isfinite(edge[0]) & np.isfinite(edge[1])
    shift = np.where(both, 0.5 * (edge[0] - edge[1]), 0.0)
    out = pts + shift[:, None] * normal
    widths = np.where(both, edge[0] + edge[1], np.nan)
    return out, widths


def trace(
    mask: Mask,
    gray: npt.NDArray[np.uint8],
    edge_level: float,
    width: float,
    spur: float = 1.5,
    skeleton: Mask | None = None,
) -> list[Stroke]:
    """The strokes of one component mask (see the module docstring); ``skeleton``: its thinning, if known."""
    skel = binarize.skeleton(mask) if skeleton is None else skeleton
    g = _graph(skel)
    edges, node_id, rings = _edges(g)
    limit = max(3.0, spur * width)
    # prune spurs: edges with an end node of degree 1 that are short, while the other end
    # is a junction; repeat until stable
    spur_nodes: set[int] = set()
    for _ in range(4):
        deg: dict[int, int] = {}
        for e in edges:
            deg[node_id[e[0]]] = deg.get(node_id[e[0]], 0) + 1
            deg[node_id[e[-1]]] = deg.get(node_id[e[-1]], 0) + 1
        keep = []
        removed = False
        for e in edges:
            a, b = node_id[e[0]], node_id[e[-1]]
            length = polyline.perimeter(_xy(g, e), False)
            spur_edge = (deg[a] == 1 and deg[b] >= 3) or (deg[b] == 1 and deg[a] >= 3)
            junction = b if deg[a] == 1 else a
            long_tip = (spur_edge and length < TIP_SPUR * width and deg[junction] == 3
                        and _points_into_corner(g, edges, node_id, e, junction, width))  # fmt: skip
            if spur_edge and (length < limit or long_tip):
                removed = True
                spur_nodes.add(junction)
                continue
            keep.append(e)
        edges = keep
        if not removed:
            break
    pts_of = [_xy(g, e) for e in edges]
    ends_of = [(node_id[e[0]], node_id[e[-1]]) for e in edges]
    # node positions and incident (edge, end) pairs
    node_pos: dict[int, FloatArray] = {}
    incident: dict[int, list[tuple[int, int]]] = {}
    for k, (a, b) in enumerate(ends_of):
        incident.setdefault(a, []).append((k, 0))
        incident.setdefault(b, []).append((k, 1))
        node_pos[a] = pts_of[k][0]
        node_pos[b] = pts_of[k][-1]
    for nid in incident:
        members = [p for p, i in node_id.items() if i == nid]
        node_pos[nid] = _xy(g, members).mean(axis=0)
    partner: dict[tuple[int, int], tuple[int, int]] = {}
    junction_at: dict[tuple[int, int], int] = {}
    cos_pair = -np.cos(np.radians(PAIR_ANGLE))
    for nid, inc in incident.items():
        if len(inc) < 2:
            continue  # an end
        dirs = []
        for k, end in inc:
            p = pts_of[k] if end == 0 else pts_of[k][::-1]
            dirs.append(_direction(p, width, 3.0 * width))
        pairs = sorted(
            (
                (float(np.dot(dirs[i], dirs[j])), i, j)
                for i in range(len(inc))
                for j in range(i + 1, len(inc))
            ),
        )
        used: set[int] = set()
        for dot, i, j in pairs:
            # two edges at a node always continue each other (a corner or a pruned spur)
            if (dot > cos_pair and len(inc) > 2) or i in used or j in used:
                continue
            used.update((i, j))
            partner[inc[i]] = inc[j]
            partner[inc[j]] = inc[i]
        if len(inc) >= 3:
            for k, end in inc:
                junction_at[(k, end)] = nid
    # chain edges into strokes
    done: set[int] = set()
    strokes_raw: list[tuple[list[FloatArray], bool, list[int], tuple[str, str], list[FloatArray]]] = []

    bends: list[int] = []

    def walk(k: int, end: int) -> tuple[list[FloatArray], list[int], tuple[int, int], bool]:
        parts: list[FloatArray] = []
        passed: list[int] = []
        cur, enter = k, end
        while True:
            done.add(cur)
            p = pts_of[cur] if enter == 0 else pts_of[cur][::-1]
            parts.append(p)
            out_end = (cur, 1 - enter)
            nxt = partner.get(out_end)
            if nxt is None:
                return parts, passed, out_end, False
            node = ends_of[cur][1 - enter]
            if len(incident[node]) >= 3:
                passed.append(node)
            elif node in spur_nodes:
                bends.append(node)
            if nxt[0] == k:
                return parts, passed, out_end, True
            cur, enter = nxt

    for k in range(len(edges)):
        if k in done:
            continue
        # start from an end with no partner, if this chain has one
        start = (k, 0)
        probe = (k, 0)
        seen_probe: set[tuple[int, int]] = set()
        while probe in partner and probe not in seen_probe:
            seen_probe.add(probe)
            q = partner[probe]
            probe = (q[0], 1 - q[1])
        start = probe if probe not in partner else (k, 0)
        first_end = start
        bends.clear()
        parts, passed, last_end, closed = walk(*start)
        tips = [node_pos[nd] for nd in bends]
        kinds = (
            "junction" if first_end in junction_at else "endpoint",
            "junction" if last_end in junction_at else "endpoint",
        )
        strokes_raw.append((parts, closed, passed, kinds if not closed else ("", ""), tips))
        # stems that end on a junction end exactly at the junction point
        if not closed:
            for end_key, which in ((first_end, 0), (last_end, -1)):
                if end_key in junction_at:
                    pos = node_pos[junction_at[end_key]]
                    if which == 0:
                        parts[0] = np.vstack([pos, parts[0]])
                    else:
                        parts[-1] = np.vstack([parts[-1], pos])
    grayf = gray.astype(np.float32)
    strokes: list[Stroke] = []
    for parts, closed, passed, kinds, tips in strokes_raw:
        pts = np.vstack(parts)
        strokes.append(
            _finish(pts, closed, kinds, [node_pos[n] for n in passed], grayf, edge_level, width, tips)
        )
    for ring in rings:
        strokes.append(_finish(_xy(g, ring), True, ("", ""), [], grayf, edge_level, width))
    return [s for s in strokes if len(s.points) >= 3 or not s.closed]


def _points_into_corner(
    g: _Graph, edges: list[list[int]], node_id: dict[int, int], spur: list[int], junction: int, width: float
) -> bool:
    """Whether ``spur`` leaves ``junction`` into the corner that its two other edges make."""

    def leaving(e: list[int]) -> npt.NDArray[np.float64]:
        pts = _xy(g, e)
        return _direction(pts if node_id[e[0]] == junction else pts[::-1], 0.5 * width, 2.0 * width)

    others = [e for e in edges if e is not spur and junction in (node_id[e[0]], node_id[e[-1]])]
    if len(others) != 2:
        return False
    da, db = leaving(others[0]), leaving(others[1])
    turn = np.pi - np.arccos(np.clip(float(da @ db), -1.0, 1.0))
    if turn < np.radians(SPUR_CORNER):
        return False
    outer = -(da + db)
    norm = float(np.hypot(*outer))
    if norm == 0.0:
        return False
    return bool(float(leaving(spur) @ (outer / norm)) >= np.cos(np.radians(30.0)))


def _sharpen(pts: FloatArray, closed: bool, at: FloatArray, width: float) -> FloatArray:
    """Rebuild the corner of a thick stroke near ``at``: where the straight sides meet.

    The sides are the least-squares lines through the samples 1 to 3 widths of arc away on
    either side; the samples within a width of ``at`` are replaced by their intersection.
    Nothing changes if the sides are nearly parallel, turn by less than ``SPUR_CORNER``,
    or meet more than 3 widths away.
    """
    n = len(pts)
    if n < 8:
        return pts
    i = int(np.argmin(np.hypot(*(pts - at).T)))
    step = np.hypot(*np.diff(pts, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    total = arc[-1] + (float(np.hypot(*(pts[0] - pts[-1]))) if closed else 0.0)
    ahead = arc - arc[i]
    if closed:
        ahead = (ahead + total / 2) % total - total / 2
    sides = []
    for side in (ahead < 0, ahead > 0):
        sel = side & (np.abs(ahead) >= width) & (np.abs(ahead) <= 3.0 * width)
        if sel.sum() < 4:
            return pts
        sides.append(pts[sel])
    apex = polyline.meet(sides[0], sides[1], SPUR_CORNER)
    if apex is None or np.hypot(*(apex - at)) > 3.0 * width:
        return pts
    inside = np.abs(ahead) < width
    out = pts.copy()
    first = int(np.flatnonzero(inside)[0]) if not closed or not inside[0] else i
    out[first] = apex
    keep = ~inside
    keep[first] = True
    return np.asarray(out[keep], dtype=np.float64)


def _finish(
    pts: FloatArray, closed: bool, kinds: tuple[str, str], passed: list[FloatArray],
    grayf: npt.NDArray[np.float32], edge_level: float, width: float, tips: list[FloatArray] | None = None,
) -> Stroke:  # fmt: skip
    centred, widths = _centre(pts, grayf, edge_level, 0.75 * width + 2.0)
    near = np.zeros(len(pts), bool)
    for q in passed:
        near |= np.hypot(*(pts - q).T) < width
    # ends at a junction keep their (exact) junction point
    if not closed:
        near[0] = near[-1] = False
    keep_pts = np.where(near[:, None], np.nan, centred)
    if not closed:
        keep_pts[0] = pts[0] if kinds[0] == "junction" else centred[0]
        keep_pts[-1] = pts[-1] if kinds[1] == "junction" else centred[-1]
    ok = np.isfinite(keep_pts[:, 0])
    pts2 = keep_pts[ok]
    w = float(np.nanmedian(widths)) if np.isfinite(widths).any() else width
    if len(pts2) < 2:
        pts2 = pts[[0, -1]]
    for tip in tips or []:
        pts2 = _sharpen(pts2, closed, tip, w)
    res = polyline.resample(pts2, closed, SPACING)
    res = polyline.smooth(res, closed, max(1.0, w / 3.0) / SPACING)
    return Stroke(points=res, closed=closed, width=w, ends=kinds if not closed else ("", ""),
                  junctions=[(float(q[0]), float(q[1])) for q in passed])  # fmt: skip
