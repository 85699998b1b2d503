"""Sweeps: pieces of like curvature and gear, convex polygons covering the footprints, tight."""
from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings, strategies as st

from dp3_cp.geometry import footprint_polygons
from dp3_cp.motion import path as pth
from dp3_cp.motion.path import Segment
from dp3_cp.motion.sweep import piece_bounds, sweep_path


def _path(pv311, alpha, line):
    segs = (Segment(-1, 0.0, 3.0), Segment(-1, alpha, 1.5 * abs(alpha) * pv311.min_turn_radius),
            Segment(1, 0.0, line), Segment(1, -alpha, 1.5 * abs(alpha) * pv311.min_turn_radius))
    return pth.sample(segs, pv311, 0.25)[0]


@settings(max_examples=15, deadline=None)
@given(alpha=st.floats(0.2, 2.5), line=st.floats(0.5, 20.0))
def test_sweeps_cover_every_interpolated_footprint_in_their_window(pv311, alpha, line):
    path = _path(pv311, alpha, line)
    polys, times = sweep_path(path, pv311)
    assert len(polys) == len(times) and all(p.is_valid and p.equals(p.convex_hull) for p in polys)
    # instants between samples too (linear interpolation, as the verifier does)
    ts = np.linspace(0.0, path[-1, 0], 600)
    x = np.interp(ts, path[:, 0], path[:, 1])
    y = np.interp(ts, path[:, 0], path[:, 2])
    h = np.interp(ts, path[:, 0], path[:, 3])
    fps = footprint_polygons(x, y, h, pv311)
    for t, fp in zip(ts, fps):
        live = np.flatnonzero((times[:, 0] <= t + 1e-9) & (t <= times[:, 1] + 1e-9))
        assert len(live)
        assert any(polys[k].contains(fp) for k in live)
    assert times[0, 0] == 0.0 and times[-1, 1] == path[-1, 0]
    assert np.all(times[1:, 0] <= times[:-1, 1] + 1e-9)  # windows chain without gaps


def test_pieces_split_at_gear_and_curvature_changes(pv311):
    path = _path(pv311, 1.0, 10.0)
    bounds = piece_bounds(path)
    gear = path[:, 4]
    for a, b in bounds:
        assert len(set(gear[a:b])) == 1  # one gear per piece (stretches a..b-1)
    # the cusp (a stand-still of gear_change_s) lies inside one piece's window
    polys, times = sweep_path(path, pv311)
    cusp_t = path[np.flatnonzero(np.diff(path[:, 4]) != 0)[0] + 1, 0]
    assert np.any((times[:, 0] < cusp_t - 1) & (times[:, 1] >= cusp_t))


def test_sweeps_are_tight(pv311):
    path = _path(pv311, 1.5, 12.0)
    polys, _ = sweep_path(path, pv311)
    swept = shapely.union_all(footprint_polygons(path[:, 1], path[:, 2], path[:, 3], pv311))
    hull_union = shapely.union_all(polys)
    assert hull_union.area <= swept.area * 1.1
    # a straight piece's hull is exactly the swept rectangle
    straight = sweep_path(pth.sample((Segment(1, 0.0, 4.0),), pv311, 0.25)[0], pv311)[0]
    assert len(straight) == 1
    assert abs(straight[0].area - (pv311.length + 4.0 + 0.01) * (pv311.width + 0.01)) < 1e-6


def test_sweep_of_a_standing_path(pv311):
    path = np.array([[0.0, 1.0, 2.0, 0.3, 1.0], [10.0, 1.0, 2.0, 0.3, 1.0]])
    polys, times = sweep_path(path, pv311)
    assert len(polys) == 1 and times.tolist() == [[0.0, 10.0]]
