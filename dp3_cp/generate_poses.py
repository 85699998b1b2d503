"""Start and park poses for the general bench layout: the free spot nearest to an anchor.

Each request names an anchor point (on the fence rectangle's side or corner, see
:mod:`dp3_cp.generate_general`), a heading and a reach (how far from the anchor
the pose may go, so that it stays by its side). Candidates are the points of a
1 m grid over the fence, tried in order of distance from the anchor; a candidate
is taken when the rig's footprint at that heading lies inside the fence shrunk
by ``clearance``, stays ``clearance`` m from every obstacle and from every pose
placed before, and ``gap`` m from every hole (so a rig standing there leaves the
holes and their turning room free). Requests are served in order, so earlier
ones get the spots nearest their anchors. All tests are vectorised shapely
predicates over chunks of candidate footprints.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from .errors import InputError, Problem
from .geometry import footprint_polygons
from .instance import Pose, RigModel

GRID_M = 1.0  #: spacing of the candidate grid (m)
CHUNK = 256  #: candidates tested in the first vectorised step (doubling after each)


@dataclass(frozen=True)
class PoseRequest:
    """Rig ``rig`` (0-based) wants its ``which`` ("start" or "park") pose near (x, y) m at ``heading_deg``."""

    rig: int
    which: str
    side: str
    x: float
    y: float
    heading_deg: float
    model: RigModel
    reach: float = math.inf  #: the pose's bit lies at most this far from the anchor (m)


def place_poses(fence: Polygon, obstacles: list[Polygon], holes: np.ndarray, requests: list[PoseRequest], *,
                gap: float, clearance: float) -> dict[tuple[int, str], Pose]:
    """Poses by (rig, which) for every request, as the module docstring says; an input error naming the
    rig, the pose and its side when no spot is free."""
    inner = fence.buffer(-clearance)
    shapely.prepare(inner)
    blocked = [o.buffer(clearance) for o in obstacles]
    hole_pts = shapely.multipoints(holes)
    x0, y0, x1, y1 = fence.bounds
    gx, gy = np.meshgrid(np.arange(math.floor(x0), math.ceil(x1) + GRID_M, GRID_M),
                         np.arange(math.floor(y0), math.ceil(y1) + GRID_M, GRID_M))
    cand = np.column_stack([gx.ravel(), gy.ravel()])
    cand = cand[shapely.contains_xy(inner, cand[:, 0], cand[:, 1])]
    cand = cand[shapely.distance(hole_pts, shapely.points(cand)) >= gap]  # the bit lies in the footprint
    out: dict[tuple[int, str], Pose] = {}
    for req in requests:
        dist = np.hypot(cand[:, 0] - req.x, cand[:, 1] - req.y)
        order = np.argsort(dist, kind="stable")
        order = order[dist[order] <= req.reach]
        block = shapely.union_all(blocked) if blocked else None
        if block is not None:
            shapely.prepare(block)
        head = math.radians(req.heading_deg)
        found = None
        s, size = 0, CHUNK
        while s < len(order):
            c = cand[order[s:s + size]]
            s, size = s + size, 2 * size
            polys = footprint_polygons(c[:, 0], c[:, 1], np.full(len(c), head), req.model)
            ok = shapely.contains(inner, polys)
            if block is not None:
                ok &= ~shapely.intersects(block, polys)
            ok &= shapely.distance(hole_pts, polys) >= gap
            hit = np.flatnonzero(ok)
            if len(hit):
                found = (c[hit[0]], polys[hit[0]])
                break
        if found is None:
            raise InputError(Problem("parameters", f"{req.which}_sides",
                                     f"no room for the {req.which} pose of R{req.rig + 1} near side "
                                     f"{req.side}: no spot within {req.reach:.0f} m of its anchor with its footprint {clearance:g} m inside the fence "
                                     f"and from obstacles and other rigs, and {gap:g} m from every hole "
                                     f"(widen the margins on that side, or fewer rigs there)"))
        (px, py), poly = found
        out[(req.rig, req.which)] = Pose.from_deg(float(px), float(py), req.heading_deg)
        blocked.append(poly.buffer(clearance))
    return out
