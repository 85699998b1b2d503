"""The collision world of one rig model on one bench: geofence, static obstacles, piles.

All checks keep a clearance ``margin`` (m) on top of the verifier's rules, so
that its 1 mm tolerances never decide: footprints grown by ``margin`` must lie
inside the geofence and off the obstacles; a pile counts as touched when a
footprint comes within ``pile_radius + margin`` of its hole.

Footprints are checked on whole arrays at once (only for the samples whose bit is
closer to the fence or an obstacle than the footprint's circumradius: a raster of the
fence shrunk by it, the obstacles grown): their corners by shapely 2's vectorised
``contains_xy`` / ``intersects_xy`` on the prepared fence and obstacles, then, for a
fence that is not convex and for obstacles, the ring edges near each footprint against
it in its own frame (a separating-axis test by hand in numpy, the same answers as shapely's
``contains`` / ``intersects`` on the footprint polygons, without building them: they cost
most of the fence tests), and an STRtree over the hole points to find the piles near a path. The distance from a hole to a footprint is the
point-to-rectangle distance in the footprint's own frame, computed by hand in
numpy because it is needed for every (sample, hole) pair at once and is a few
lines of arithmetic (shapely would build one polygon per pair). The ``_many``
variants check one path placed at many origins in one call (a table's
repeated relative poses): one raster look-up for all samples, one shapely call
for the samples near a boundary, one bulk STRtree query for the piles.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from ..geometry import footprint_box, footprint_corners, footprint_polygons, segments_meet_boxes
from ..instance import Instance, RigModel

RASTER_CELL = 0.5  #: m, cell of the raster of certainly clear bit positions
QUAD_SEGS = 8  #: segments per quarter circle of the buffers that bound the raster's clear region
FEW = 64  #: footprints per call below which shapely tests their polygons (its per-call cost is lower there)
TREE_EDGES = 48  #: ring edges above which the footprint tests look the edges near each bit up in an STRtree


class CollisionWorld:
    """What the bench forbids to one rig model (lengths in m, headings in rad)."""

    def __init__(self, instance: Instance, model: RigModel, margin: float = 0.08):
        self.instance = instance
        self.model = model
        self.margin = float(margin)
        self.fence = instance.geofence_polygon()
        self.fence_boundary = self.fence.exterior
        self.convex_fence = bool(self.fence.convex_hull.area - self.fence.area <= 1e-9 * self.fence.area)
        shapely.prepare(self.fence)
        obs = instance.obstacle_polygons()
        self.obstacles = shapely.union_all(obs) if obs else None
        if obs:
            shapely.prepare(self.obstacles)
        self._fence_edges = _Edges([self.fence]) if not self.convex_fence else None
        self._obstacle_edges = _Edges(obs) if obs else None
        self.ids = [t.id for t in instance.targets]
        self.index = {tid: k for k, tid in enumerate(self.ids)}
        self.tx = np.array([t.x for t in instance.targets])
        self.ty = np.array([t.y for t in instance.targets])
        self.tree = shapely.STRtree(shapely.points(self.tx, self.ty))
        self._raster: np.ndarray | None = None
        self._raster_origin = (0.0, 0.0)
        self._near: dict[tuple, np.ndarray] = {}
        self.touch_dist = model.pile_radius + self.margin
        #: m: every footprint grown by the margin lies within this distance of its bit
        self.circumradius = float(np.hypot(max(model.bit_to_front, model.bit_to_rear) + self.margin,
                                           model.width / 2.0 + self.margin)) + 1e-6

    # -- standing and moving footprints ----------------------------------------------
    def footprints_ok(self, x, y, h, slack: float = 0.0) -> np.ndarray:
        """Per pose: the footprint grown by the margin (less ``slack`` m) is inside the fence and off every obstacle.

        A rectangle is inside the fence when its four corners are (shapely ``contains_xy``, no
        polygons built) and, with a fence that is not convex, the fence's ring does not meet it; it
        meets an obstacle when a corner lies in one or an obstacle's ring meets it
        (:func:`~dp3_cp.geometry.segments_meet_boxes`, on the ring edges near each bit). Calls on fewer
        than ``FEW`` footprints test their shapely polygons instead (the same answers; numpy's
        per-step overhead is larger there).
        """
        grow = self.margin - slack
        x, y, h = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, h))
        if len(x) < FEW and (self._fence_edges is not None or self._obstacle_edges is not None):
            polys = footprint_polygons(x, y, h, self.model, grow)  # few: shapely's calls cost less
            ok = shapely.contains(self.fence, polys)
            if self.obstacles is not None:
                ok &= ~shapely.intersects(self.obstacles, polys)
            return ok
        c = footprint_corners(x, y, h, self.model, grow)
        cx, cy = c[..., 0].ravel(), c[..., 1].ravel()
        ok = shapely.contains_xy(self.fence, cx, cy).reshape(-1, 4).all(axis=1)
        box = footprint_box(self.model, grow)
        if self._fence_edges is not None and ok.any():
            ok[ok] = ~self._fence_edges.meet(x[ok], y[ok], h[ok], *box)
        if self._obstacle_edges is not None and ok.any():
            ok[ok] = ~(shapely.intersects_xy(self.obstacles, cx, cy).reshape(-1, 4)[ok].any(axis=1)
                       | self._obstacle_edges.meet(x[ok], y[ok], h[ok], *box))
        return ok

    def _build_raster(self) -> None:
        """Cells (``RASTER_CELL`` m) in which any bit position keeps every footprint clear of fence and obstacles.

        A cell is clear when its centre lies in the fence shrunk, less the obstacles grown, by the
        footprint's circumradius plus half the cell's diagonal (shapely buffers, one vectorised
        ``contains_xy`` over all cell centres). The buffers' arcs are polygons whose chords cut
        inside the true arcs, so the radius is enlarged by 1 / cos(pi / (4 QUAD_SEGS)): every chord
        then lies at least the radius from its arc's centre and the clear region is never too
        large (a cell left out is merely checked exactly).
        """
        x0, y0, x1, y1 = self.fence.bounds
        cs = RASTER_CELL
        nx, ny = int(math.ceil((x1 - x0) / cs)) + 1, int(math.ceil((y1 - y0) / cs)) + 1
        need = (self.circumradius + cs * math.sqrt(0.5)) / math.cos(math.pi / (4 * QUAD_SEGS))
        safe = self.fence.buffer(-need, quad_segs=QUAD_SEGS)
        if self.obstacles is not None:
            safe = safe.difference(self.obstacles.buffer(need, quad_segs=QUAD_SEGS))
        gx, gy = np.meshgrid(x0 + (np.arange(nx) + 0.5) * cs, y0 + (np.arange(ny) + 0.5) * cs, indexing="ij")
        self._raster = shapely.contains_xy(safe, gx.ravel(), gy.ravel()).reshape(nx, ny)
        self._raster_origin = (x0, y0)

    def bits_clear(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Per bit position: certainly clear (its cell of the safe raster); False means "check exactly"."""
        if self._raster is None:
            self._build_raster()
        x0, y0 = self._raster_origin
        i = np.floor((x - x0) / RASTER_CELL).astype(int)
        j = np.floor((y - y0) / RASTER_CELL).astype(int)
        nx, ny = self._raster.shape
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        out = np.zeros(len(x), bool)
        out[inside] = self._raster[i[inside], j[inside]]
        return out

    def bits_unclear(self, path: np.ndarray) -> np.ndarray:
        """Mask of the samples whose bit is not certainly clear (see :meth:`bits_clear`)."""
        return ~self.bits_clear(path[:, 1], path[:, 2])

    def path_ok(self, path: np.ndarray) -> bool:
        """True when every footprint of ``path`` (grown by the margin) is inside the fence and off obstacles.

        Samples whose bit lies in a cell of the safe raster (every point of the cell farther from
        the fence and the obstacles than the footprint's circumradius) are clear without more
        ado; the others are checked exactly with shapely.
        """
        far = self.bits_clear(path[:, 1], path[:, 2])
        if far.all():
            return True
        idx = np.flatnonzero(~far)
        return bool(np.all(self.footprints_ok(path[idx, 1], path[idx, 2], path[idx, 3])))

    def paths_ok_many(self, x: np.ndarray, y: np.ndarray, h: np.ndarray, coarse_every: int = 8) -> np.ndarray:
        """Per row of (R, N) sample arrays (R placements of one path): :meth:`path_ok` of the row.

        One raster look-up for all R x N bits; the samples not certainly clear are then tested
        exactly with shapely, first every ``coarse_every``-th column (a quick rejection of rows),
        then the rest of the surviving rows, each in one vectorised call.
        """
        unclear = ~self.bits_clear(x.ravel(), y.ravel()).reshape(x.shape)
        ok = np.ones(len(x), bool)
        for cols in (slice(None, None, coarse_every), slice(None)):
            sub = unclear[:, cols] & ok[:, None]
            r, c = np.nonzero(sub)
            if len(r) == 0:
                continue
            cidx = np.arange(x.shape[1])[cols][c]
            good = self.footprints_ok(x[r, cidx], y[r, cidx], h[r, cidx])
            ok[r[~good]] = False
            if cols == slice(None):
                break
            unclear[r[good], cidx[good]] = False  # checked already
        return ok

    def poses_surely_blocked(self, x: np.ndarray, y: np.ndarray, h: np.ndarray, slack: float = 1e-6) -> np.ndarray:
        """Per row of (R, P) pose arrays: some footprint, grown by the margin less ``slack`` m, leaves the
        fence or meets an obstacle (so the same pose moved by less than ``slack`` fails :meth:`path_ok`).
        Bits in the safe raster are clear without more ado, the others are tested in one shapely call."""
        bad = np.zeros(x.shape, bool)
        r, c = np.nonzero(~self.bits_clear(x.ravel(), y.ravel()).reshape(x.shape))
        if len(r):
            bad[r, c] = ~self.footprints_ok(x[r, c], y[r, c], h[r, c], slack)
        return bad.any(axis=1)

    def touched_many(self, local: np.ndarray, ox: np.ndarray, oy: np.ndarray, oh: np.ndarray,
                     last: np.ndarray, reach: float, excludes: np.ndarray) -> list[frozenset[str]]:
        """:meth:`touched` for one path placed at R origins at once.

        ``local``: the (N, 5) path in the origin's frame; ``ox, oy, oh`` (R,): the origin poses;
        ``last`` (R, 3): the exact last pose of each placement in its origin's frame (the placed
        path ends exactly on its destination); ``excludes`` (R, 2): hole indices left out per row
        (-1: none). The holes near each origin come from one bulk STRtree query; their distances
        to the footprints are computed in the origin's frame, where every row shares the path's
        headings.
        """
        out: list[frozenset[str]] = [frozenset()] * len(ox)
        radius = math.ceil(reach + self.touch_dist)
        rr, hh = self.tree.query(shapely.points(ox, oy), predicate="dwithin", distance=radius)
        keep = (hh != excludes[rr, 0]) & (hh != excludes[rr, 1])
        rr, hh = rr[keep], hh[keep]
        if len(rr) == 0:
            return out
        c, s = np.cos(oh[rr]), np.sin(oh[rr])
        dx, dy = self.tx[hh] - ox[rr], self.ty[hh] - oy[rr]
        qx, qy = c * dx + s * dy, -s * dx + c * dy  # the holes in their origin's frame
        body = local[:-1]
        # on a regular bench the same hole positions recur around many origins: holes within 1 um of
        # each other in their origins' frames share one evaluation against the shared samples
        _, first, inv = np.unique(np.round(np.column_stack([qx, qy]) * 1e6), axis=0, return_index=True,
                                  return_inverse=True)
        inv = inv.ravel()
        ux, uy = qx[first], qy[first]
        # the same sound pre-filter as touched(): bits on every 4th sample farther than this cannot touch
        sub = body[::4]
        bit = np.hypot(ux[:, None] - sub[None, :, 1], uy[:, None] - sub[None, :, 2]).min(axis=1)[inv]
        bit = np.minimum(bit, np.hypot(qx - last[rr, 0], qy - last[rr, 1]))
        keep = bit < self.circumradius + self.touch_dist + 1.0
        rr, hh, qx, qy, inv = rr[keep], hh[keep], qx[keep], qy[keep], inv[keep]
        if len(rr) == 0:
            return out
        dist = self._footprint_distance
        used, back = np.unique(inv, return_inverse=True)
        d = dist(ux[used][:, None] - body[None, :, 1], uy[used][:, None] - body[None, :, 2],
                 np.cos(body[:, 3])[None, :], np.sin(body[:, 3])[None, :]).min(axis=1)[back.ravel()]
        d = np.minimum(d, dist(qx - last[rr, 0], qy - last[rr, 1], np.cos(last[rr, 2]), np.sin(last[rr, 2])))
        hit = d < self.touch_dist
        found: dict[int, list[str]] = {}
        for r, k in zip(rr[hit].tolist(), hh[hit].tolist()):
            found.setdefault(r, []).append(self.ids[k])
        for r, ids in found.items():
            out[r] = frozenset(ids)
        return out

    # -- piles ---------------------------------------------------------------------------
    def near_holes(self, x: float, y: float, radius: float) -> np.ndarray:
        """Indices of the holes within ``radius`` m of a point (STRtree; cached by point and radius)."""
        key = (round(x, 6), round(y, 6), round(radius, 3))
        hit = self._near.get(key)
        if hit is None:
            hit = np.sort(self.tree.query(Point(x, y), predicate="dwithin", distance=radius))
            self._near[key] = hit
        return hit

    def hole_distances(self, path: np.ndarray, holes: np.ndarray) -> np.ndarray:
        """(N, M) distances (m) from holes ``holes`` (indices) to the footprints at each sample."""
        x, y, h = path[:, 1:2], path[:, 2:3], path[:, 3:4]
        return self._footprint_distance(self.tx[holes][None, :] - x, self.ty[holes][None, :] - y, np.cos(h), np.sin(h))

    def pair_distances(self, holes: np.ndarray, x: np.ndarray, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """(K,) distances (m) from hole ``holes[k]`` (indices) to the footprint at pose ``x[k], y[k], h[k]``."""
        return self._footprint_distance(self.tx[holes] - x, self.ty[holes] - y, np.cos(h), np.sin(h))

    def _reachable(self, path: np.ndarray, holes: np.ndarray) -> np.ndarray:
        """The holes of ``holes`` (indices) some footprint of ``path`` may come within the touch distance of:
        the others are farther than the circumradius + touch distance from every bit position, tested on
        every 4th sample and the last (samples are at most 0.5 m apart, so each is within 1 m of one tested)."""
        sub = np.concatenate([path[::4], path[-1:]])
        bit = np.hypot(self.tx[holes][None, :] - sub[:, 1:2], self.ty[holes][None, :] - sub[:, 2:3]).min(axis=0)
        return holes[bit < self.circumradius + self.touch_dist + 1.0]

    def meets_holes(self, path: np.ndarray, holes: np.ndarray, coarse: int = 8) -> bool:
        """Whether a footprint of ``path`` comes within the touch distance of a hole of ``holes`` (indices):
        ``hole_distances(path, holes).min() < touch_dist``, the same answer found faster: the holes out of
        reach left out (:meth:`_reachable`), every ``coarse``-th sample tested first (a hit there is a hit),
        then all of them."""
        holes = self._reachable(path, holes)
        if not len(holes):
            return False
        if coarse > 1 and self.hole_distances(path[::coarse], holes).min() < self.touch_dist:
            return True
        return bool(self.hole_distances(path, holes).min() < self.touch_dist)

    def _footprint_distance(self, px, py, c, s) -> np.ndarray:
        """Distances (m) from points at offsets (px, py) from the bit to the un-grown footprint of
        heading (cos, sin) = (c, s); arrays broadcast."""
        u = c * px + s * py
        v = -s * px + c * py
        m = self.model
        du = np.maximum(np.maximum(-m.bit_to_rear - u, u - m.bit_to_front), 0.0)
        dv = np.maximum(np.abs(v) - m.width / 2.0, 0.0)
        return np.hypot(du, dv)

    def touched(self, path: np.ndarray, reach: float, exclude: tuple[str, ...] = ()) -> frozenset[str]:
        """Holes (ids, other than ``exclude``) whose pile disc any footprint of ``path`` comes within the margin of."""
        near = self.near_holes(float(path[0, 1]), float(path[0, 2]), math.ceil(reach + self.touch_dist))
        ex = [self.index[e] for e in exclude if e in self.index]
        near = near[~np.isin(near, ex)]
        if len(near) == 0:
            return frozenset()
        near = self._reachable(path, near)
        if len(near) == 0:
            return frozenset()
        d = self.hole_distances(path, near).min(axis=0)
        return frozenset(self.ids[k] for k in near[d < self.touch_dist])

    def dwell_touches(self, x: float, y: float, h: float, exclude: str) -> frozenset[str]:
        """Holes whose piles the footprint standing at ``(x, y, h)`` touches (other than ``exclude``)."""
        pose = np.array([[0.0, x, y, h, 1.0]])
        return self.touched(pose, self.model.length, (exclude,))


class _Edges:
    """The ring edges of polygons (their exterior rings); an STRtree over them when there are more than
    ``TREE_EDGES`` (fewer: every footprint is paired with every edge)."""

    def __init__(self, polygons) -> None:
        rings = [np.asarray(pg.exterior.coords)[:-1] for pg in polygons]
        self.p = np.concatenate(rings)
        self.q = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
        self.tree = shapely.STRtree(shapely.linestrings(np.stack([self.p, self.q], axis=1))) \
            if len(self.p) > TREE_EDGES else None

    def meet(self, x: np.ndarray, y: np.ndarray, h: np.ndarray, rear: float, front: float, half: float) -> np.ndarray:
        """Per footprint (bit at ``x, y``, heading ``h``; the box ``[rear, front] x [-half, half]`` in its
        frame, m): some edge meets it (:func:`~dp3_cp.geometry.segments_meet_boxes`)."""
        n = len(x)
        if self.tree is None:
            foot, edge = np.repeat(np.arange(n), len(self.p)), np.tile(np.arange(len(self.p)), n)
        else:  # the edges within reach of each bit (every corner is this close to it)
            reach = float(np.hypot(max(-rear, front), half)) + 1e-6
            foot, edge = self.tree.query(shapely.points(x, y), predicate="dwithin", distance=reach)
        c, s = np.cos(h[foot]), np.sin(h[foot])
        px, py = self.p[edge, 0] - x[foot], self.p[edge, 1] - y[foot]
        qx, qy = self.q[edge, 0] - x[foot], self.q[edge, 1] - y[foot]
        meet = segments_meet_boxes(c * px + s * py, c * py - s * px, c * qx + s * qy, c * qy - s * qx,
                                   rear, front, half)
        out = np.zeros(n, bool)
        out[foot[meet]] = True
        return out
