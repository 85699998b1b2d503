"""Footprints and angle helpers, vectorised over numpy arrays.

One footprint function serves the motion planner, the verifier and the plots:
the footprint of a rig at bit pose ``(x, y, heading)`` is the rectangle
``length x width`` aligned with the heading, reaching ``bit_to_front`` ahead of
the bit and ``length - bit_to_front`` behind it, centred on the centre line.
Coordinates in metres, headings in radians.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Polygon

from .instance import Pose, RigModel


def wrap_angle(a):
    """Angles (float or array, radians) wrapped to [-pi, pi)."""
    return np.mod(np.asarray(a, dtype=float) + math.pi, 2 * math.pi) - math.pi if np.ndim(a) else \
        (float(a) + math.pi) % (2 * math.pi) - math.pi


def footprint_box(model: RigModel, inflate: float = 0.0) -> tuple[float, float, float]:
    """The footprint in the bit's own frame, ``(rear, front, half)`` (m): it spans ``[rear, front]`` along the
    heading and ``[-half, half]`` across; ``inflate`` grows each side."""
    return -(model.bit_to_rear + inflate), model.bit_to_front + inflate, model.width / 2.0 + inflate


def footprint_corners(x: np.ndarray, y: np.ndarray, heading: np.ndarray, model: RigModel,
                      inflate: float = 0.0) -> np.ndarray:
    """Corners (N, 4, 2) of the footprints at bit poses; ``inflate`` grows each side (m).

    Order: front-left, rear-left, rear-right, front-right (counter-clockwise).
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    h = np.atleast_1d(np.asarray(heading, dtype=float))
    rear, front, half = footprint_box(model, inflate)
    local = np.array([[front, half], [rear, half], [rear, -half], [front, -half]])  # (4, 2)
    c, s = np.cos(h)[:, None], np.sin(h)[:, None]
    cx = x[:, None] + c * local[None, :, 0] - s * local[None, :, 1]
    cy = y[:, None] + s * local[None, :, 0] + c * local[None, :, 1]
    return np.stack([cx, cy], axis=-1)


def footprint_polygons(x: np.ndarray, y: np.ndarray, heading: np.ndarray, model: RigModel,
                       inflate: float = 0.0) -> np.ndarray:
    """Shapely polygons (array of N) of the footprints at bit poses."""
    corners = footprint_corners(x, y, heading, model, inflate)
    return shapely.polygons(corners)


def segments_meet_boxes(u0: np.ndarray, v0: np.ndarray, u1: np.ndarray, v1: np.ndarray, rear: float,
                        front: float, half: float) -> np.ndarray:
    """Per segment ``(u0, v0) -> (u1, v1)`` (arrays, m): it meets the closed box
    ``[rear, front] x [-half, half]`` (touching and collinear count).

    Separating axes: the box's two axes (the segment's bounding box against the box) and the
    segment's normal (the box's corners not all strictly on one side of its line). With the
    segments in each footprint's own frame this is the footprint-against-ring-edge test: with every
    corner of a footprint strictly inside a simple polygon, the footprint lies in the polygon exactly
    when no edge of its ring meets it (shapely's ``contains`` also accepts the degenerate touches,
    which count as leaving here). By hand in numpy: it runs on thousands of (footprint, edge) pairs
    per call, where shapely would build a polygon for each footprint."""
    hit = (np.maximum(u0, u1) >= rear) & (np.minimum(u0, u1) <= front) & \
        (np.maximum(v0, v1) >= -half) & (np.minimum(v0, v1) <= half)
    du, dv = u1 - u0, v1 - v0
    c0 = du * v0 - dv * u0
    side = [du * cv - dv * cu - c0 for cu, cv in ((rear, -half), (rear, half), (front, -half), (front, half))]
    lo, hi = np.minimum.reduce(side), np.maximum.reduce(side)
    return hit & (lo <= 0) & (hi >= 0)


def footprint(pose: Pose, model: RigModel, inflate: float = 0.0) -> Polygon:
    """The footprint polygon of one pose."""
    return footprint_polygons(np.array([pose.x]), np.array([pose.y]), np.array([pose.heading]), model, inflate)[0]


def circles(x: np.ndarray, y: np.ndarray, radius: float, quad_segs: int = 16) -> np.ndarray:
    """Shapely disc polygons (array) of ``radius`` m around points (piles)."""
    pts = shapely.points(np.atleast_1d(np.asarray(x, float)), np.atleast_1d(np.asarray(y, float)))
    return shapely.buffer(pts, radius, quad_segs=quad_segs)


def disc_obstacles(x, y, radius: float, quad_segs: int = 8) -> tuple[tuple[tuple[float, float], ...], ...]:
    """Obstacle rings (vertex tuples, m) of polygons that circumscribe the discs of ``radius`` m around
    the points (piles turned into obstacles: the polygon's edges lie outside the disc)."""
    r_out = radius / math.cos(math.pi / (4 * quad_segs))
    return tuple(tuple(map(tuple, np.asarray(p.exterior.coords)[:-1]))
                 for p in circles(np.asarray(x, float), np.asarray(y, float), r_out, quad_segs=quad_segs))
