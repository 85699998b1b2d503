"""Topology of a drill pattern: neighbour graph, rows, distances to the geofence, open areas.

This is the pattern analysis behind the search heuristics of Mansouri et al.
2016 (section 5): holes closer than a distance threshold are neighbours
(``networkx`` graph; distances by numpy, :func:`near_pairs`); the directions of the
neighbour edges are clustered by K-means (``scikit-learn``) and the cluster
whose edges chain the holes into the fewest, longest lines gives the rows;
where the order the holes are listed in runs along fewer rows (drill plans
number holes row by row; :func:`listed_rows`), those are the rows: rows bent
far along arcs have no one axis, and the straight diagonals of a square grid
look like rows near the arcs' feet.
Edge directions are axial (an edge has no sense), so K-means runs on the
doubled-angle unit vectors ``(cos 2a, sin 2a)``.

Conventions: coordinates in metres, angles in radians. A :class:`Rows` object
numbers rows 0, 1, ... by their offset along the row normal and orders the
holes of each row along the row direction, which points away from the geofence
(position 0 of a row is the end nearest the fence).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import Polygon

from .instance import Instance

DEFAULT_NEIGHBOUR_FACTOR = 1.35  #: neighbour threshold = factor x median nearest-neighbour distance


def hole_points(instance: Instance) -> tuple[list[str], np.ndarray]:
    """Target ids and their positions (n, 2) in metres, in instance order."""
    ids = [t.id for t in instance.targets]
    pts = np.array([[t.x, t.y] for t in instance.targets], dtype=float).reshape(-1, 2)
    return ids, pts


#: rows of the distance matrix computed at once by :func:`near_pairs` (memory: this many x n floats)
BLOCK = 1024


def _distance_blocks(points: np.ndarray):
    """(first row, distances (rows, n) m) of ``points`` (n, 2) to all of them, in blocks of :data:`BLOCK` rows,
    each point's distance to itself set to infinity."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    for a in range(0, len(pts), BLOCK):
        d = np.hypot(pts[a:a + BLOCK, None, 0] - pts[None, :, 0], pts[a:a + BLOCK, None, 1] - pts[None, :, 1])
        d[np.arange(len(d)), np.arange(a, a + len(d))] = np.inf
        yield a, d


def nearest_distances(points: np.ndarray) -> np.ndarray:
    """Each point's distance (m) to its nearest other point (inf for a single point)."""
    return np.concatenate([d.min(axis=1) for _, d in _distance_blocks(points)]) if len(points) else np.zeros(0)


def near_pairs(points: np.ndarray, radius: float, k: int = 0) -> list[tuple[int, int]]:
    """Ordered index pairs (i, j), i != j, sorted, where j is within ``radius`` m of i or among the ``k``
    nearest other points of i, every point tied with the k-th included (distances compared to within
    1 um, so that rounding never decides).

    Written with numpy, not a spatial index: a bench holds at most a few thousand holes, whose distances
    in blocks of rows take milliseconds, where importing scikit-learn's neighbour search takes seconds
    (before the first motion table is built)."""
    tol = 1e-6
    out: list[tuple[int, int]] = []
    for a, d in _distance_blocks(points):
        hit = d <= radius + tol
        kk = min(k, d.shape[1] - 1)
        if kk > 0:
            kth = np.partition(d, kk - 1, axis=1)[:, kk - 1]
            hit |= d <= kth[:, None] + tol
        rows, cols = np.nonzero(hit)
        out += [(a + int(i), int(j)) for i, j in zip(rows, cols) if a + i != j]
    return out


def neighbour_threshold(points: np.ndarray, factor: float = DEFAULT_NEIGHBOUR_FACTOR) -> float:
    """A neighbour distance (m): ``factor`` times the median nearest-neighbour distance."""
    if len(points) < 2:
        return 0.0
    return float(np.median(nearest_distances(points)) * factor)


def neighbour_graph(ids: Sequence[str], points: np.ndarray, threshold: float | None = None) -> nx.Graph:
    """Holes as nodes (attribute ``pos``), an edge between holes closer than ``threshold`` m.

    Edge attributes: ``length`` (m) and ``angle`` (axial direction in [0, pi), rad).
    ``threshold`` defaults to :func:`neighbour_threshold`.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    g = nx.Graph()
    for i, hid in enumerate(ids):
        g.add_node(hid, pos=(float(points[i, 0]), float(points[i, 1])), index=i)
    if len(ids) < 2:
        g.graph["threshold"] = 0.0
        return g
    r = neighbour_threshold(points) if threshold is None else float(threshold)
    g.graph["threshold"] = r
    for i, j in near_pairs(points, r):
        if j > i:
            d = points[j] - points[i]
            g.add_edge(ids[i], ids[j], length=float(math.hypot(*d)),
                       angle=float(math.atan2(d[1], d[0]) % math.pi))
    return g


@dataclass(frozen=True)
class Rows:
    """Holes grouped into roughly parallel rows.

    ``rows[k]`` lists the hole ids of row k in order along ``direction`` (rad);
    rows are numbered by increasing offset along the normal (``direction + pi/2``).
    ``n_clusters`` is the K-means cluster count used, ``row_cluster`` the cluster
    whose edges form the rows, ``cluster_angles`` the axial centre of each cluster (rad).
    """

    rows: tuple[tuple[str, ...], ...]
    direction: float
    n_clusters: int
    row_cluster: int
    cluster_angles: tuple[float, ...]
    structured: bool = True  #: whether the holes form rows at all (see :func:`row_structure`)

    def row_of(self) -> dict[str, int]:
        """Hole id -> row number."""
        return {h: k for k, row in enumerate(self.rows) for h in row}

    def position_of(self) -> dict[str, int]:
        """Hole id -> position along its row (0 = the end nearest the geofence)."""
        return {h: i for row in self.rows for i, h in enumerate(row)}

    def neighbours_in_row(self, hole: str) -> list[str]:
        """The holes before and after ``hole`` in its row."""
        k, i = self.row_of()[hole], self.position_of()[hole]
        row = self.rows[k]
        return [row[j] for j in (i - 1, i + 1) if 0 <= j < len(row)]


def _axial_features(angles: np.ndarray) -> np.ndarray:
    return np.column_stack([np.cos(2 * angles), np.sin(2 * angles)])


def _cluster_edges(angles: np.ndarray, n_clusters: int | None, seed: int) -> tuple[np.ndarray, np.ndarray, int]:
    """K-means labels and axial centre angles of edge directions; k chosen by silhouette when None."""
    from sklearn.cluster import KMeans
    from sklearn.metrics import silhouette_score
    feats = _axial_features(angles)
    distinct = len(np.unique(np.round(feats, 3), axis=0))
    candidates = [n_clusters] if n_clusters is not None else [k for k in (2, 3, 4) if k <= distinct]
    candidates = [min(k, distinct) for k in candidates] or [1]
    best: tuple[float, np.ndarray, np.ndarray, int] | None = None
    for k in candidates:
        k = max(1, min(k, len(angles)))
        km = KMeans(n_clusters=k, n_init=5, random_state=seed).fit(feats)
        labels = km.labels_
        if n_clusters is None and 1 < len(set(labels)) < len(feats):  # the silhouette needs 2..n-1 labels
            score = float(silhouette_score(feats, labels))
        else:
            score = 0.0
        centres = np.mod(np.arctan2(km.cluster_centers_[:, 1], km.cluster_centers_[:, 0]) / 2.0, math.pi)
        if best is None or score > best[0] + 1e-9:
            best = (score, labels, centres, k)
    assert best is not None
    return best[1], best[2], best[3]


def find_rows(graph: nx.Graph, n_clusters: int | None = None, seed: int = 0,
              fence: Polygon | None = None) -> Rows:
    """Rows of a pattern from its neighbour graph (see the module docstring).

    ``n_clusters`` fixes the K-means cluster count (default: 2 to 4 by silhouette score).
    With a ``fence`` the row direction points away from the geofence: the end of
    the rows with the smaller mean distance to the fence boundary comes first.
    """
    nodes = list(graph.nodes)
    pos = {h: np.array(graph.nodes[h]["pos"]) for h in nodes}
    edges = list(graph.edges(data=True))
    if not edges:
        return Rows(tuple((h,) for h in nodes), 0.0, 0, -1, (), len(nodes) <= 1)
    angles = np.array([d["angle"] for _, _, d in edges])
    labels, centres, k = _cluster_edges(angles, n_clusters, seed)
    best = None
    for c in range(k):
        sub = nx.Graph()
        sub.add_nodes_from(nodes)
        sub.add_edges_from((u, v) for (u, v, _), lab in zip(edges, labels) if lab == c)
        if sub.number_of_edges() == 0:
            continue
        comps = list(nx.connected_components(sub))
        # rows are lines: a cluster whose edges branch (degree > 2) merges several directions
        branching = sum(1 for _, deg in sub.degree() if deg > 2) / len(nodes)
        # then the fewest lines = longest rows; ties broken by the shorter mean edge length
        mean_len = float(np.mean([d["length"] for (_, _, d), lab in zip(edges, labels) if lab == c]))
        key = (branching > 0.05, len(comps), mean_len)
        if best is None or key < best[0]:
            best = (key, c, comps)
    assert best is not None
    _, c, comps = best
    theta = float(centres[c])
    u = np.array([math.cos(theta), math.sin(theta)])
    if fence is not None:
        # orient u so that position 0 of a row is its end nearest the fence
        ends = []
        for comp in comps:
            if len(comp) < 2:
                continue
            s = sorted(comp, key=lambda h: float(pos[h] @ u))
            ends.append((s[0], s[-1]))
        if ends and _last_nearer(fence, pos, [list(e) for e in ends]):
            u = -u
            theta = (theta + math.pi) % (2 * math.pi)
    n = np.array([-u[1], u[0]])
    ordered = [sorted(comp, key=lambda h: float(pos[h] @ u)) for comp in comps]
    chained = chain_rows(pos, theta)
    if len(chained) < len(ordered):  # jitter or curvature broke the cluster's lines: the chains hold
        ordered = chained
    structured = row_structure(ordered, len(nodes), pos)
    listed = listed_rows(pos)  # drill plans list holes row by row: rows however far they bend
    if (not structured or len(listed) < len(ordered)) and row_structure(listed, len(nodes), pos,
                                                                        2 * MIN_ROW_HOLES):
        theta, structured = _listed_direction(pos, listed), True
        u = np.array([math.cos(theta), math.sin(theta)])
        ordered = [r if pos[r[0]] @ u <= pos[r[-1]] @ u else r[::-1] for r in listed]
        if fence is not None and _last_nearer(fence, pos, ordered):  # position 0 nearest the fence
            ordered, theta = [r[::-1] for r in ordered], (theta + math.pi) % (2 * math.pi)
        n = np.array([-math.sin(theta), math.cos(theta)])
    if not structured:  # a scatter: sweep bands along its long axis stand in for rows
        theta, ordered = sweep_bands(pos, float(graph.graph.get("threshold", 0.0)))
        u, n = np.array([math.cos(theta), math.sin(theta)]), np.array([-math.sin(theta), math.cos(theta)])
        ordered = [sorted(b, key=lambda h: float(pos[h] @ u)) for b in ordered]
    ordered.sort(key=lambda row: float(np.mean([pos[h] @ n for h in row])))
    return Rows(tuple(tuple(r) for r in ordered), theta, k, c, tuple(float(a) for a in centres), structured)


def sweep_bands(pos: Mapping[str, np.ndarray], width: float) -> tuple[float, list[list[str]]]:
    """Bands of holes without row structure: the long axis of the holes (principal component,
    rad) and the holes grouped by their offset across it into bands ``width`` m wide (at least
    1 m), so that a boustrophedon over the bands sweeps the pattern without leaving holes
    behind."""
    ids = list(pos)
    pts = np.array([pos[h] for h in ids], dtype=float).reshape(-1, 2)
    if len(ids) < 2:
        return 0.0, [ids]
    centred = pts - pts.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    theta = float(math.atan2(vt[0, 1], vt[0, 0]) % math.pi)
    n = np.array([-math.sin(theta), math.cos(theta)])
    off = centred @ n
    band = np.floor((off - off.min()) / max(width, 1.0)).astype(int)
    return theta, [[ids[i] for i in np.nonzero(band == b)[0]] for b in sorted(set(band.tolist()))]


def chain_rows(pos: Mapping[str, np.ndarray], theta: float, cone: float = math.radians(35.0),
               gap_factor: float = 1.6) -> list[list[str]]:
    """Rows as chains of holes along the axis ``theta`` (rad), for jittered and curved patterns.

    Each hole may be followed by one hole ahead of it (positive projection on the axis) within
    ``cone`` rad of the axis and at most ``gap_factor`` times the typical spacing (the median
    distance to the nearest such hole) away; links are taken greedily, the best aligned and
    shortest first (cost: distance times ``1 + 2 sin(angle)``), each hole keeping at most one
    predecessor and one successor. Since every link moves forward along the axis the chains
    have no cycles; each is a row in order along the axis. Written by hand: a greedy matching
    over a few hundred candidate links, simpler than a general assignment.
    """
    ids = list(pos)
    if len(ids) < 2:
        return [[h] for h in ids]
    pts = np.array([pos[h] for h in ids], dtype=float)
    u = np.array([math.cos(theta), math.sin(theta)])
    d = pts[None, :, :] - pts[:, None, :]  # d[i, j] = p_j - p_i
    dist = np.hypot(d[..., 0], d[..., 1])
    along = d @ u
    with np.errstate(invalid="ignore", divide="ignore"):
        ang = np.arccos(np.clip(along / np.where(dist > 0, dist, 1.0), -1.0, 1.0))
    ok = (along > 1e-6) & (ang <= cone)
    near = np.where(ok, dist, np.inf).min(axis=1)
    finite = near[np.isfinite(near)]
    if finite.size == 0:
        return [[h] for h in ids]
    limit = gap_factor * float(np.median(finite))
    ii, jj = np.nonzero(ok & (dist <= limit))
    cost = dist[ii, jj] * (1.0 + 2.0 * np.sin(ang[ii, jj]))
    succ: dict[int, int] = {}
    pred: dict[int, int] = {}
    for k in np.argsort(cost, kind="stable"):
        i, j = int(ii[k]), int(jj[k])
        if i in succ or j in pred:
            continue
        succ[i], pred[j] = j, i
    rows = []
    for i in range(len(ids)):
        if i in pred:
            continue
        row = [i]
        while row[-1] in succ:
            row.append(succ[row[-1]])
        rows.append([ids[k] for k in row])
    return rows


def _last_nearer(fence: Polygon, pos: Mapping[str, np.ndarray], rows: Sequence[Sequence[str]]) -> bool:
    """Whether the last holes of the ``rows`` (of two holes or more) are nearer the fence boundary,
    on average, than their first holes."""
    rows = [r for r in rows if len(r) > 1]
    if not rows:
        return False
    boundary = fence.exterior
    first = np.mean([boundary.distance(shapely.Point(*pos[r[0]])) for r in rows])
    last = np.mean([boundary.distance(shapely.Point(*pos[r[-1]])) for r in rows])
    return bool(last < first)


def cross_rows(pos: Mapping[str, np.ndarray], rows: Rows) -> list[list[str]]:
    """The lines across ``rows``: chains of holes (:func:`chain_rows`) along ``rows.direction + pi / 2``,
    ordered by their mean offset along ``rows.direction`` (the columns of a grid; zigzags on a
    staggered pattern)."""
    u = np.array([math.cos(rows.direction), math.sin(rows.direction)])
    lines = chain_rows(pos, rows.direction + math.pi / 2)
    lines.sort(key=lambda line: float(np.mean([pos[h] @ u for h in line])))
    return lines


def row_gap(pos: Mapping[str, np.ndarray], rows: Sequence[Sequence[str]], direction: float) -> float:
    """The median distance (m) between adjacent rows of two holes or more (their mean offsets along
    the normal of ``direction``, rad), pieces of one line (offsets within a quarter of the median
    nearest-hole distance, as where an obstacle cuts a row) counted once; ``inf`` with fewer than
    two such lines."""
    n = np.array([-math.sin(direction), math.cos(direction)])
    offsets = sorted(float(np.mean([pos[h] @ n for h in row])) for row in rows if len(row) >= 2)
    steps = np.diff(offsets)
    if steps.size:
        steps = steps[steps > 0.25 * float(np.median(nearest_distances(np.array(list(pos.values())))))]
    return float(np.median(steps)) if steps.size else math.inf


def listed_rows(pos: Mapping[str, np.ndarray], cone: float = math.radians(35.0),
                gap_factor: float = 1.6) -> list[list[str]]:
    """Rows from the order the holes are listed in (``pos`` in that order), as drill plans number
    them row by row: consecutive holes stay in one row while each step is at most ``gap_factor``
    times the median step long and turns by at most ``cone`` rad from the step before it. This
    follows rows however far they bend; for holes listed in no row order it gives short fragments,
    which :func:`row_structure` refuses."""
    ids = list(pos)
    if len(ids) < 2:
        return [ids]
    steps = np.diff(np.array([pos[h] for h in ids], dtype=float), axis=0)
    length = np.hypot(steps[:, 0], steps[:, 1])
    limit = gap_factor * float(np.median(length))
    rows, last = [[ids[0]]], None
    for k, (step, size) in enumerate(zip(steps, length)):
        turn_ok = last is None or float(step @ last) >= math.cos(cone) * size * float(np.hypot(*last))
        if 0.0 < size <= limit and turn_ok:
            rows[-1].append(ids[k + 1])
            last = step
        else:
            rows.append([ids[k + 1]])
            last = None
    return rows


def _listed_direction(pos: Mapping[str, np.ndarray], rows: Sequence[Sequence[str]]) -> float:
    """The mean axial direction (rad, in [0, pi)) of the links of ``rows``."""
    d = np.concatenate([np.diff(np.array([pos[h] for h in r], dtype=float), axis=0) for r in rows if len(r) > 1])
    a = 2.0 * np.arctan2(d[:, 1], d[:, 0])
    return float((0.5 * math.atan2(float(np.sin(a).sum()), float(np.cos(a).sum()))) % math.pi)


MIN_ROW_HOLES = 3  #: rows shorter than this do not count as row structure
MIN_ROW_SHARE = 0.75  #: share of the holes that must lie in such rows for the pattern to have rows


MAX_ROW_TURN = math.radians(20.0)  #: median turn between consecutive links of a row, at most


def row_structure(rows: Sequence[Sequence[str]], n_holes: int,
                  pos: Mapping[str, np.ndarray] | None = None, min_holes: int = MIN_ROW_HOLES) -> bool:
    """Whether ``rows`` are a row structure worth sequencing along: at least
    :data:`MIN_ROW_SHARE` of the holes in rows of ``min_holes`` holes or more (a random
    scatter chains into many short fragments) and, with the positions ``pos``, rows that run
    straight: the median turn between consecutive links of the rows is at most
    :data:`MAX_ROW_TURN` (jittered or arched rows turn by a few degrees, chains through a
    scatter by tens)."""
    if n_holes < 2 * MIN_ROW_HOLES:
        return any(len(r) > 1 for r in rows)
    in_rows = sum(len(r) for r in rows if len(r) >= min_holes)
    if in_rows < MIN_ROW_SHARE * n_holes:
        return False
    if pos is None:
        return True
    turns = []
    for r in rows:
        p = np.array([pos[h] for h in r], dtype=float)
        if len(p) < 3:
            continue
        a = np.arctan2(*(np.diff(p, axis=0)[:, ::-1].T))
        turns += list(np.abs((np.diff(a) + math.pi) % (2 * math.pi) - math.pi))
    return not turns or float(np.median(turns)) <= MAX_ROW_TURN


def instance_rows(instance: Instance, threshold: float | None = None, n_clusters: int | None = None,
                  seed: int = 0) -> tuple[nx.Graph, Rows]:
    """Neighbour graph and rows of an instance's holes, row direction pointing away from the fence."""
    ids, pts = hole_points(instance)
    g = neighbour_graph(ids, pts, threshold)
    return g, find_rows(g, n_clusters, seed, fence=instance.geofence_polygon())


def fence_distance(fence: Polygon, points: np.ndarray) -> np.ndarray:
    """Distance (m) from each point (n, 2) to the geofence boundary (vectorised)."""
    pts = shapely.points(np.asarray(points, dtype=float).reshape(-1, 2))
    return shapely.distance(fence.exterior, pts)


@dataclass(frozen=True)
class RowEndDistances:
    """Distance (m) from each hole to the geofence measured along its row, towards either end.

    ``to_start``: along ``-direction`` (towards position 0 of the rows, the fence end);
    ``to_end``: along ``+direction``.
    """

    to_start: Mapping[str, float]
    to_end: Mapping[str, float]


def fence_distance_along(fence: Polygon, points: np.ndarray, angle: float) -> np.ndarray:
    """Distance (m) from each point (n, 2) along direction ``angle`` (rad) to the geofence boundary
    (vectorised ray casting; ``inf`` where the ray leaves no boundary, i.e. never for a point inside)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    minx, miny, maxx, maxy = fence.bounds
    reach = 2.0 * math.hypot(maxx - minx, maxy - miny) + 1.0
    ends = pts + reach * np.array([math.cos(angle), math.sin(angle)])
    rays = shapely.linestrings(np.stack([pts, ends], axis=1))
    hits = shapely.intersection(rays, fence.exterior)
    d = shapely.distance(shapely.points(pts), hits)
    return np.where(shapely.is_empty(hits), np.inf, d)


def row_end_distances(fence: Polygon, ids: Sequence[str], points: np.ndarray, direction: float
                      ) -> RowEndDistances:
    """:class:`RowEndDistances` of holes for a row ``direction`` (rad)."""
    back = fence_distance_along(fence, points, direction + math.pi)
    fwd = fence_distance_along(fence, points, direction)
    return RowEndDistances(dict(zip(ids, map(float, back))), dict(zip(ids, map(float, fwd))))


def open_holes(graph: nx.Graph, fence: Polygon, room: float,
               min_gap: float = math.radians(120.0)) -> frozenset[str]:
    """Holes next to an open area, where a rig can enter or leave the pattern.

    A hole is open when the directions to its neighbours leave a gap of at least
    ``min_gap`` rad (it is not surrounded by other holes) and, along the middle of
    the largest gap, a disc of radius ``room / 2`` centred ``room`` m away lies inside
    the geofence and holds no hole (there is free ground the size of a rig there).
    ``room`` (m) is typically the rig length (from its RigModel).
    """
    nodes = list(graph.nodes)
    if not nodes:
        return frozenset()
    pts = np.array([graph.nodes[h]["pos"] for h in nodes], dtype=float).reshape(-1, 2)
    out = []
    for i, h in enumerate(nodes):
        nb = np.array([graph.nodes[m]["pos"] for m in graph.neighbors(h)], dtype=float).reshape(-1, 2)
        gap, bisector = _largest_gap(pts[i], nb)
        if gap < min_gap:
            continue
        c = pts[i] + room * np.array([math.cos(bisector), math.sin(bisector)])
        disc = shapely.Point(*c).buffer(room / 2.0)
        if not fence.contains(disc):
            continue
        if np.any(np.hypot(*(pts - c).T) < room / 2.0):
            continue
        out.append(h)
    return frozenset(out)


def _largest_gap(center: np.ndarray, others: np.ndarray) -> tuple[float, float]:
    """Largest angular gap (rad) between directions from ``center`` to ``others`` and its bisector (rad)."""
    if len(others) == 0:
        return 2 * math.pi, 0.0
    d = others - center
    a = np.sort(np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * math.pi))
    ext = np.concatenate([a, [a[0] + 2 * math.pi]])
    gaps = np.diff(ext)
    k = int(np.argmax(gaps))
    return float(gaps[k]), float((ext[k] + gaps[k] / 2.0) % (2 * math.pi))


def order_rows(rows: Rows, order: Iterable[int] | None = None, alternate: bool = True) -> list[str]:
    """Holes in a boustrophedon over the rows: rows in ``order`` (default 0, 1, ...), every other
    row reversed when ``alternate`` (so consecutive rows are joined at the same end)."""
    seq: list[str] = []
    for j, k in enumerate(range(len(rows.rows)) if order is None else order):
        row = list(rows.rows[k])
        seq += row[::-1] if alternate and j % 2 == 1 else row
    return seq
