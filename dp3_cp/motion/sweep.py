"""Swept polygons of a sampled path: the path cut into pieces of like curvature and
gear, each piece's swept footprint covered by one convex polygon.

A piece ends where the gear changes, where the curvature changes class
(straight, turning left, turning right), and where it grows longer than
``max_len`` (m) or turns more than ``max_turn`` (rad), so that the convex hull
of its footprints stays close to the area the footprints actually cover (for a
straight piece the hull *is* the swept area). Hulls come from shapely
(``multipoints`` + ``convex_hull``, vectorised over all pieces).

``sweep_times[k] = (t0, t1)`` (s): the piece's footprint is inside
``sweeps[k]`` for ``t0 <= t <= t1``; a stand-still at a cusp belongs to the piece
that arrives there.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Polygon

from ..geometry import footprint_corners, wrap_angle
from ..instance import RigModel

HULL_INFLATE = 0.005  #: m; covers the bulge of the rotating footprint between two samples


def piece_bounds(path: np.ndarray, max_len: float = 3.0, max_turn: float = math.radians(8.0),
                 max_straight: float = 4.0) -> list[tuple[int, int]]:
    """Sample index ranges ``(i0, i1)`` (inclusive, sharing end samples) of the pieces of a path."""
    n = len(path)
    if n <= 1:
        return [(0, max(n - 1, 0))]
    dxy = np.diff(path[:, 1:3], axis=0)
    ds = np.hypot(dxy[:, 0], dxy[:, 1])
    dh = wrap_angle(np.diff(path[:, 3]))
    gear = path[:-1, 4]
    curv = np.where(ds > 1e-9, dh / np.maximum(ds, 1e-12), 0.0)
    cls = np.where(ds <= 1e-9, 0, gear * (2 + np.sign(np.where(np.abs(curv) < 1e-6, 0.0, curv))))
    bounds: list[tuple[int, int]] = []
    i0 = 0
    cur_cls = None
    acc_len = acc_turn = 0.0
    for i in range(n - 1):
        c = cls[i]
        if c == 0:  # standing still: stays with the piece that arrived here
            continue
        straight = abs(c) == 2
        limit = max_straight if straight else max_len
        if cur_cls is not None and (c != cur_cls or acc_len + ds[i] > limit + 1e-9
                                    or acc_turn + abs(dh[i]) > max_turn + 1e-12):
            bounds.append((i0, i))
            i0 = i
            acc_len = acc_turn = 0.0
        cur_cls = c
        acc_len += ds[i]
        acc_turn += abs(dh[i])
    bounds.append((i0, n - 1))
    return bounds


def hulls(path: np.ndarray, bounds: list[tuple[int, int]], model: RigModel,
          inflate: float = HULL_INFLATE) -> np.ndarray:
    """Convex hulls (array of polygons) of the footprints of each piece."""
    idx = np.concatenate([np.arange(a, b + 1) for a, b in bounds])
    piece = np.concatenate([np.full(b - a + 1, k) for k, (a, b) in enumerate(bounds)])
    corners = footprint_corners(path[idx, 1], path[idx, 2], path[idx, 3], model, inflate)  # (M, 4, 2)
    pts = corners.reshape(-1, 2)
    owner = np.repeat(piece, 4)
    mp = shapely.multipoints(pts, indices=owner)
    return shapely.convex_hull(mp)


def piece_times(path: np.ndarray, bounds: list[tuple[int, int]]) -> np.ndarray:
    """(K, 2) time windows (s) of the pieces; a piece keeps a stand-still at its end."""
    t = path[:, 0]
    xy = path[:, 1:3]
    out = np.empty((len(bounds), 2))
    n = len(path)
    for k, (a, b) in enumerate(bounds):
        e = b
        while e + 1 < n and np.all(np.abs(xy[e + 1] - xy[b]) < 1e-9):
            e += 1
        out[k] = (t[a], t[e])
    return out


def sweep_path(path: np.ndarray, model: RigModel, max_len: float = 3.0, max_turn: float = math.radians(8.0),
               max_straight: float = 4.0) -> tuple[list[Polygon], np.ndarray]:
    """Sweep polygons and their time windows (K, 2) of a sampled path (N, 5: t, x, y, heading rad, gear)."""
    path = np.asarray(path, float)
    bounds = piece_bounds(path, max_len, max_turn, max_straight)
    return list(hulls(path, bounds, model)), piece_times(path, bounds)
