"""Parts of the raster fit measured against known geometry: straight stretches, exact projection."""

from __future__ import annotations

import numpy as np

import solver
from solver.raster import fit, polyline


def test_straight_runs_find_the_straight_parts_of_a_stadium_and_not_its_arcs():
    spacing = 0.5
    top = np.column_stack([np.arange(0.0, 40.0, spacing), np.zeros(80)])
    ang = np.arange(-np.pi / 2, np.pi / 2, spacing / 10.0)
    cap = np.column_stack([40.0 + 10.0 * np.cos(ang), 10.0 + 10.0 * np.sin(ang)])
    bottom = np.column_stack([np.arange(40.0, 0.0, -spacing), np.full(80, 20.0)])
    pts = np.vstack([top, cap, bottom])
    runs = polyline.straight_runs(pts, 0.15, int(24 / spacing))
    assert len(runs) == 2
    for (lo, hi, centre, direction), (a, b) in zip(
        runs, [(0, 79), (len(pts) - 80, len(pts) - 1)], strict=True
    ):
        # each run covers its side, give or take the few samples where the arc is still within 0.15 px
        assert abs(lo - a) <= 4 and abs(hi - b) <= 4, (lo, hi, a, b)
        assert abs(direction[1]) < 1e-9 and abs(abs(direction[0]) - 1.0) < 1e-9
        assert abs(centre[1] - pts[a, 1]) < 1e-9


def test_local_projection_gives_the_exact_distance_to_a_kappa_curve():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = np.column_stack([60 * np.cos(t), 40 * np.sin(t)])
    curve = solver.fit(ring, closed=True, measure=False)
    m = len(curve.controls)
    # probe points: on segment s at parameter u, pushed off along the normal by a known amount
    seg = rng.integers(0, m, 400)
    u = rng.uniform(0.05, 0.95, 400)
    on = curve.evaluate(seg + u)
    tangent = np.gradient(curve.evaluate(np.clip(seg + u + np.array([[-1e-6], [1e-6]]), 0, m)), axis=0)[0]
    tangent /= np.hypot(*tangent.T)[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    push = rng.uniform(-0.8, 0.8, 400)
    probe = on + push[:, None] * normal
    # the probes in the order of the trace: sort by segment, and give each the index of its point
    order = np.lexsort((u, seg))
    probe, push, normal, seg = probe[order], push[order], normal[order], seg[order]
    idx = [int(np.searchsorted(seg, k)) for k in range(m)]
    d, off = fit.nearest(curve, probe, normal, idx)
    assert np.allclose(d, np.abs(push), atol=1e-7), np.abs(d - np.abs(push)).max()
    assert np.allclose(off, push, atol=1e-7)
