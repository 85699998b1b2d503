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
    """Sample index ranges ``(i0, i1)`` (inclusive, sharing end samples) of the pieces of a path.

    Stretches are classed by gear and curvature sign (standing still joins the stretch
    before it); a run of one class is cut every ``max_len`` m (``max_straight`` on
    straight runs) and every ``max_turn`` rad of accumulated turning.
    """
    n = len(path)
    if n <= 1:
        return [(0, max(n - 1, 0))]
    dxy = np.diff(path[:, 1:3], axis=0)
    ds = np.hypot(dxy[:, 0], dxy[:, 1])
    dh = wrap_angle(np.diff(path[:, 3]))
    gear = path[:-1, 4]
    curv = np.where(ds > 1e-9, dh / np.maximum(ds, 1e-12), 0.0)
    cls = np.where(ds <= 1e-9, 0.0, gear * (2 + np.sign(np.where(np.abs(dh) < 1e-12, 0.0, curv))))
    # standing still keeps the class of the stretch before (forward fill; a leading stand-still the next one)
    idx = np.where(cls != 0, np.arange(len(cls)), -1)
    idx = np.maximum.accumulate(idx)
    first = int(np.argmax(cls != 0)) if np.any(cls != 0) else 0
    idx[idx < 0] = first
    cls = cls[idx]
    run = np.concatenate([[0], np.cumsum(cls[1:] != cls[:-1])])
    starts = np.flatnonzero(np.concatenate([[True], run[1:] != run[:-1]]))
    cum_len = np.cumsum(ds)
    cum_turn = np.cumsum(np.abs(dh))
    base_len = np.repeat(np.concatenate([[0.0], cum_len])[starts], np.diff(np.append(starts, len(ds))))
    base_turn = np.repeat(np.concatenate([[0.0], cum_turn])[starts], np.diff(np.append(starts, len(ds))))
    in_len = cum_len - ds - base_len  # length of the run before each stretch
    in_turn = cum_turn - np.abs(dh) - base_turn
    limit = np.where(np.abs(cls) == 2, max_straight, max_len)
    piece = run * 1_000_000 + np.floor(in_len / limit + 1e-9).astype(np.int64) * 1000 + \
        np.floor(in_turn / max_turn + 1e-12).astype(np.int64)
    cuts = np.flatnonzero(piece[1:] != piece[:-1]) + 1  # stretch index where a new piece starts
    edges = [0] + cuts.tolist() + [n - 1]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:])]


def hulls(path: np.ndarray, bounds: list[tuple[int, int]], model: RigModel,
          inflate: float = HULL_INFLATE) -> np.ndarray:
    """Convex hulls (array of polygons) of the footprints of each piece, grown by ``inflate``.

    Every sample of the piece contributes (between two samples the verifier interpolates
    linearly, and the footprint then stays in the hull of the two up to a millimetre).
    """
    idx = np.concatenate([np.arange(a, b + 1) for a, b in bounds])
    owner = np.concatenate([np.full(b - a + 1, k) for k, (a, b) in enumerate(bounds)])
    corners = footprint_corners(path[idx, 1], path[idx, 2], path[idx, 3], model, inflate)  # (M, 4, 2)
    return shapely.convex_hull(shapely.multipoints(corners.reshape(-1, 2), indices=np.repeat(owner, 4)))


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
