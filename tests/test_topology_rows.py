"""Topology heuristics: neighbour graph, rows by K-means, fence distances, open areas."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings, strategies as st
from shapely.geometry import Polygon

from dp3_cp.instance import Instance, Target
from dp3_cp import topology
from dp3_cp.topology import (fence_distance, find_rows, instance_rows, neighbour_graph, open_holes,
                             order_rows)


def staggered(n_rows: int, per_row: int, spacing: float = 16.0, burden: float = 14.0, rot_deg: float = 0.0,
              jitter: float = 0.0, seed: int = 0) -> tuple[list[str], np.ndarray, list[list[str]]]:
    """Hole ids, positions and the true rows (ids in order along +x of the pattern frame)."""
    rng = np.random.default_rng(seed)
    ids, pts, rows = [], [], []
    c, s = math.cos(math.radians(rot_deg)), math.sin(math.radians(rot_deg))
    for k in range(n_rows):
        row = []
        for i in range(per_row):
            x = i * spacing + (spacing / 2 if k % 2 else 0.0) + rng.uniform(-jitter, jitter)
            y = k * burden + rng.uniform(-jitter, jitter)
            hid = f"H{k}_{i}"
            ids.append(hid)
            pts.append((c * x - s * y, s * x + c * y))
            row.append(hid)
        rows.append(row)
    return ids, np.array(pts), rows


def rotate(points, rot_deg):
    c, s = math.cos(math.radians(rot_deg)), math.sin(math.radians(rot_deg))
    return [(c * x - s * y, s * x + c * y) for x, y in points]


@settings(max_examples=15, deadline=None)
@given(rot=st.floats(0.0, 360.0), jitter=st.floats(0.0, 0.8), seed=st.integers(0, 1000))
def test_rows_found_on_rotated_jittered_staggered_pattern(rot, jitter, seed):
    ids, pts, truth = staggered(5, 9, rot_deg=rot, jitter=jitter, seed=seed)
    g = neighbour_graph(ids, pts)
    rows = find_rows(g, seed=seed)
    assert sorted(map(frozenset, rows.rows), key=sorted) == sorted(map(frozenset, truth), key=sorted)
    # the row direction is the pattern's x axis (up to the sense of the rows)
    d = (rows.direction - math.radians(rot)) % math.pi
    assert min(d, math.pi - d) < math.radians(3.0)
    # holes are in order along the row (either sense), and rows are numbered in order across
    for row in rows.rows:
        k = next(j for j, t in enumerate(truth) if set(t) == set(row))
        assert list(row) in (truth[k], truth[k][::-1])
    order = [next(j for j, t in enumerate(truth) if set(t) == set(row)) for row in rows.rows]
    assert order in (list(range(5)), list(range(4, -1, -1)))


def test_neighbour_graph_threshold_and_edge_angles():
    ids, pts, _ = staggered(2, 3)
    g = neighbour_graph(ids, pts, threshold=16.5)
    # along a row 16 m apart; the diagonal sqrt(14^2 + 8^2) = 16.12 m; across two holes 32 m: no edge
    assert g.has_edge("H0_0", "H0_1") and g.has_edge("H0_0", "H1_0")
    assert not g.has_edge("H0_0", "H0_2")
    assert math.isclose(g.edges["H0_0", "H0_1"]["angle"], 0.0, abs_tol=1e-9)
    assert math.isclose(g.edges["H0_0", "H1_0"]["length"], math.hypot(8, 14))


def brute_near_pairs(pts: np.ndarray, radius: float, k: int) -> set[tuple[int, int]]:
    """near_pairs by its definition, pair by pair."""
    n = len(pts)
    out = set()
    for i in range(n):
        d = sorted((math.dist(pts[i], pts[j]), j) for j in range(n) if j != i)
        kth = d[min(k, n - 1) - 1][0] if k else -1.0
        out |= {(i, j) for dist, j in d if dist <= radius + 1e-6 or dist <= kth + 1e-6}
    return out


@settings(max_examples=25, deadline=None)
@given(n=st.integers(2, 40), k=st.integers(0, 5), radius=st.floats(0.0, 30.0), grid=st.booleans(),
       seed=st.integers(0, 10_000), block=st.integers(1, 8))
def test_near_pairs_is_its_definition(n, k, radius, grid, seed, block):
    """Within the radius (inclusive) or among the k nearest, every point tied with the k-th included,
    whatever the block size of the distance rows; nearest_distances is the smallest of a row."""
    rng = np.random.default_rng(seed)
    pts = (np.array([(16.0 * (i % 5), 14.0 * (i // 5)) for i in range(n)]) if grid  # ties everywhere
           else rng.uniform(0, 60, size=(n, 2)))
    old = topology.BLOCK
    topology.BLOCK = block
    try:
        got = topology.near_pairs(pts, radius, k)
        near = topology.nearest_distances(pts)
    finally:
        topology.BLOCK = old
    assert got == sorted(got) and len(set(got)) == len(got)
    assert set(got) == brute_near_pairs(pts, radius, k)
    assert np.allclose(near, [min(math.dist(p, q) for j, q in enumerate(pts) if j != i) for i, p in enumerate(pts)])


def fenced_instance(rot: float = 0.0, start_margin: float = 8.0, end_margin: float = 40.0) -> Instance:
    ids, pts, _ = staggered(4, 6)
    fence = rotate([(-start_margin, -17.0), (88.0 + end_margin, -17.0), (88.0 + end_margin, 59.0),
                    (-start_margin, 59.0)], 0.0)
    c, s = math.cos(math.radians(rot)), math.sin(math.radians(rot))
    pts = [(c * x - s * y, s * x + c * y) for x, y in pts]
    fence = rotate(fence, rot)
    targets = tuple(Target(h, float(x), float(y), 15.0) for h, (x, y) in zip(ids, pts))
    return Instance(name="fenced", geofence=tuple(fence), targets=targets, rigs=(), models={})


def test_rows_point_away_from_the_fence():
    for rot in (0.0, 123.0):
        inst = fenced_instance(rot)
        _, rows = instance_rows(inst)
        # position 0 of every row is the end nearest the tight fence (the x_min side)
        assert all(row[0].endswith("_0") for row in rows.rows)


def test_fence_distance_vectorised():
    fence = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    d = fence_distance(fence, np.array([[5.0, 5.0], [1.0, 5.0], [9.5, 9.0]]))
    assert np.allclose(d, [5.0, 1.0, 0.5])


def test_open_holes_are_row_ends_by_free_ground():
    inst = fenced_instance()
    g, rows = instance_rows(inst)
    open_set = open_holes(g, inst.geofence_polygon(), room=14.2)
    # the far end (40 m of free ground) is open; the tight end (8 m) and the interior are not
    assert {"H1_5", "H2_5"} <= open_set
    assert not any(h.endswith("_0") for h in open_set)
    assert not any(h.split("_")[1] in {"1", "2", "3"} for h in open_set)
    # with the fence moved in on the far end too, nothing is open
    tight = fenced_instance(end_margin=8.0)
    g2, _ = instance_rows(tight)
    assert open_holes(g2, tight.geofence_polygon(), room=14.2) == frozenset()


def test_order_rows_boustrophedon():
    inst = fenced_instance()
    _, rows = instance_rows(inst)
    seq = order_rows(rows, order=[1, 0])
    assert seq[:6] == list(rows.rows[1]) and seq[6:] == list(rows.rows[0])[::-1]
    assert len(order_rows(rows)) == 24


def square(n_rows: int, per_row: int, spacing: float, burden: float, rot_deg: float, jitter: float, seed: int):
    """Hole ids and positions of a square pattern (rows along +x of the pattern frame), and the true columns."""
    rng = np.random.default_rng(seed)
    ids, pts = [], []
    for k in range(n_rows):
        for i in range(per_row):
            ids.append(f"H{k}_{i}")
            pts.append((i * spacing + rng.uniform(-jitter, jitter), k * burden + rng.uniform(-jitter, jitter)))
    cols = [[f"H{k}_{i}" for k in range(n_rows)] for i in range(per_row)]
    return ids, np.array(rotate(pts, rot_deg)), cols


@settings(max_examples=10, deadline=None)
@given(rot=st.floats(0.0, 360.0), jitter=st.floats(0.0, 0.4), seed=st.integers(0, 1000))
def test_cross_rows_are_the_columns_in_order_and_row_gaps_the_burden(rot, jitter, seed):
    ids, pts, cols = square(4, 10, 3.6, 3.0, rot, jitter, seed)
    rows = find_rows(neighbour_graph(ids, pts), seed=seed)
    pos = dict(zip(ids, pts))
    lines = topology.cross_rows(pos, rows)
    assert sorted(map(frozenset, lines), key=sorted) == sorted(map(frozenset, cols), key=sorted)
    order = [next(j for j, c in enumerate(cols) if set(c) == set(line)) for line in lines]
    assert order in (list(range(10)), list(range(9, -1, -1)))  # in order along the rows
    assert abs(topology.row_gap(pos, rows.rows, rows.direction) - 3.0) < 0.3
    assert abs(topology.row_gap(pos, lines, rows.direction + math.pi / 2) - 3.6) < 0.3


def test_row_gap_counts_the_pieces_of_one_line_once():
    pos = {h: np.array(p, float) for h, p in {"a": (0, 0), "b": (4, 0), "c": (20, 0), "d": (24, 0),
                                              "e": (0, 5), "f": (4, 5), "g": (0, 10), "h": (4, 10)}.items()}
    assert topology.row_gap(pos, [["a", "b"], ["c", "d"], ["e", "f"], ["g", "h"]], 0.0) == 5.0  # a-b, c-d: one line
    assert topology.row_gap(pos, [["a", "b"]], 0.0) == math.inf
