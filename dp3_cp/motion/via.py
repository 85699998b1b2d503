"""Motions of two words joined at a staging pose, for motions the local planner cannot make in one word.

The local planner plans one word (at most three turns and a spiral-line-spiral) in the origin's frame.
A rig that ends a row facing into the pattern may need to back out into open ground and turn there
before it drives to its park pose (or, at the start, the other way round); a rig at the open end of
rows 4 m apart must change lanes in open ground, not beside its own piles, before it drives along the
next row. Such a motion is two words joined at a **staging pose**: a pose just clear of a hole along a
grid heading (the end of a lane) or on a grid over the fence (spacing the rig's width, every heading),
whose footprint is inside the fence, off the obstacles and the other rigs' start and park footprints,
and clear of the pile of every hole (so it is usable whatever has been drilled).

:class:`ViaMotions` (a mixin of the oracle) tries, for a start or park leg, the staging positions nearest
to a straight detour ``|A v| + |v B|``; for a move between two holes farther apart than the tables'
neighbour radius, the staging poses on the two holes' lanes only (a few per query: the lazy loop asks
for every far pair that fails). In order of detour, it keeps the fastest joined motion and stops at the
first staging pose whose detour at top speed cannot beat it. Each half is an ordinary oracle query
(memoised, checked exactly, the origin's own pile avoided past the staging pose); the joined word is one
transition, its path the two words sampled one after the other (the first ends on the staging pose to
far below a millimetre), its touches the union of theirs.

No library of the stack plans multi-leg manoeuvres for a car-like rig; this is a small search over the
oracle's own queries, written by hand.

Lengths in metres, durations in seconds, headings in radians.
"""
from __future__ import annotations

import math

import numpy as np
import shapely

from ..geometry import footprint_polygons
from ..instance import Pose, RigModel
from .api import PARK, START, Endpoint, Transition
from . import path as pth
from .lazy import LazyTransition, Placed, Word

BLOCK = 1024  #: staging poses whose distances to every hole are computed at once
VIA = "via"  #: endpoint kind of a staging pose: ref the rig's id, heading its index in the rig's list


def staging_poses(world, grid: list[float], spacing: float, stands: list = ()) -> list[Pose]:
    """Candidate staging poses whose footprint (grown by the margin) is inside the fence, off the obstacles,
    off the ``stands`` (polygons: where other rigs stand at the start or for good) and clear of every
    hole's pile disc: first the poses just clear of a hole along each heading of ``grid`` (the rig backed
    out of it, or driven past it: the ends of a row's lane), then the poses on a ``spacing`` m grid over
    the fence at every heading."""
    m = world.model
    heads = np.asarray(grid, float)
    ux, uy = np.cos(heads)[None, :], np.sin(heads)[None, :]
    tx, ty = world.tx[:, None], world.ty[:, None]
    x, y, h = [], [], []
    for d in (-(m.bit_to_front + world.touch_dist + 0.05), m.bit_to_rear + world.touch_dist + 0.05):
        x.append((tx + d * ux).ravel())
        y.append((ty + d * uy).ravel())
        h.append(np.broadcast_to(heads[None, :], (len(world.tx), len(heads))).ravel())
    x0, y0, x1, y1 = world.fence.bounds
    xs, ys = np.meshgrid(np.arange(x0 + spacing / 2, x1, spacing), np.arange(y0 + spacing / 2, y1, spacing))
    x.append(np.repeat(xs.ravel(), len(grid)))
    y.append(np.repeat(ys.ravel(), len(grid)))
    h.append(np.tile(heads, xs.size))
    x, y, h = np.concatenate(x), np.concatenate(y), np.concatenate(h)
    keep = world.footprints_ok(x, y, h) if len(x) else np.zeros(0, bool)
    x, y, h = x[keep], y[keep], h[keep]
    if len(stands) and len(x):
        keep = ~shapely.intersects(shapely.union_all(list(stands)),
                                   footprint_polygons(x, y, h, m, world.margin))
        x, y, h = x[keep], y[keep], h[keep]
    if len(world.tx) and len(x):  # in blocks of poses (a 600-hole bench has tens of thousands of them)
        keep = np.zeros(len(x), bool)
        poses, every = np.column_stack([np.zeros(len(x)), x, y, h]), np.arange(len(world.tx))
        for a in range(0, len(x), BLOCK):
            keep[a:a + BLOCK] = world.hole_distances(poses[a:a + BLOCK], every).min(axis=1) >= world.touch_dist
        x, y, h = x[keep], y[keep], h[keep]
    return [Pose(float(a), float(b), float(c)) for a, b, c in zip(x, y, h)]


def segments_of(tr: Transition) -> tuple[pth.Segment, ...] | None:
    """The word of a transition the oracle made (None for one that keeps no word)."""
    src = tr.__dict__.get("_src")
    return src.word.segment_tuple() if isinstance(src, Placed) else None


def joined(first: Transition, second: Transition, model: RigModel, step: float, o: Pose, g: Pose,
           avoided: frozenset[str]) -> Transition | None:
    """One transition from ``first.origin`` to ``second.dest`` made of the two words one after the other."""
    a, b = segments_of(first), segments_of(second)
    if a is None or b is None:
        return None
    segs = pth.clean(a + b)
    duration, length, cusps = pth.measure(segs, model)
    return LazyTransition.placed(first.origin, second.dest, duration, length, cusps,
                                 Placed(Word(model, step, segs), o, g), first.touches | second.touches,
                                 avoided, f"{first.family}|via|{second.family}")


class ViaMotions:
    """Motions through staging poses (a mixin of :class:`~.oracle.Oracle`, which holds ``_staging``: rig id ->
    its staging poses, and ``_via_memo``: (rig id, origin, destination, piles) -> the answer)."""

    def staging(self, rig_id: str) -> tuple[list[Pose], np.ndarray]:
        """The staging poses of a rig (off the other rigs' start and park footprints) and their (N, 3) array
        x, y, heading (computed once)."""
        cache = self._staging
        if rig_id not in cache:
            stands = [self.footprint(e, r.id) for r in self.instance.rigs if r.id != rig_id
                      for e in (Endpoint.start(r.id), Endpoint.park(r.id))]
            poses = staging_poses(self.world(self.model_of(rig_id)), self.grid, self.model_of(rig_id).width, stands)
            cache[rig_id] = (poses, np.array([(p.x, p.y, p.heading) for p in poses]).reshape(-1, 3))
        return cache[rig_id]

    def via_pose(self, endpoint: Endpoint) -> Pose:
        return self.staging(endpoint.ref)[0][endpoint.heading]

    def via_motion(self, rig_id: str, origin: Endpoint, dest: Endpoint, piles: frozenset[str]) -> Transition | None:
        """The fastest motion found through one staging pose, avoiding ``piles``, or None (memoised).

        A start or park leg tries the staging positions nearest to a straight detour, at most
        ``params.via_positions`` of them, every heading at each; the half at the rig's own start or park
        pose first (it is shared by every leg of that rig). A move between two holes farther apart than
        the tables' neighbour radius tries the lanes only (:func:`lane_poses`): the rig backs straight
        out of the first hole along its heading to a staging pose, or reaches one from which it drives
        straight into the second."""
        if VIA in (origin.kind, dest.kind) or self.params.via_positions <= 0:
            return None
        memo = self._via_memo
        key = (rig_id, origin, dest, piles)
        if key not in memo:
            memo[key] = self._via_search(rig_id, origin, dest, piles)
        return memo[key]

    def _via_search(self, rig_id: str, origin: Endpoint, dest: Endpoint, piles: frozenset[str]) -> Transition | None:
        model = self.model_of(rig_id)
        arr = self.staging(rig_id)[1]
        o, g = self.pose(origin), self.pose(dest)
        if origin.is_hole and dest.is_hole:
            if math.hypot(g.x - o.x, g.y - o.y) <= self.neighbour_radius():
                return None
            tries = lane_poses(arr, o, g, self.params.via_positions, model.width / 2.0)
            # its halves searched as the tables search (two tiers; it is tried for every far pair that fails)
            shared, limits = False, (self.params.table_max_tier, self.params.table_max_checks)
        elif origin.kind == START or dest.kind == PARK:
            tries = detour_order(arr, o, g, self.params.via_positions)
            shared, limits = True, (self.params.max_tier, self.params.max_checks)
        else:
            return None
        after = piles | {origin.ref} if origin.is_hole else piles
        best: Transition | None = None
        searched = 0  # staging poses whose own half (not shared by other queries) was searched
        for k, detour in tries:
            if (best is not None and detour / model.max_speed >= best.duration_s) or searched >= self.params.via_tries:
                break
            v = Endpoint(VIA, rig_id, k)
            # past the staging pose the origin's own pile is one to avoid like the others; a leg's half at
            # the rig's start or park pose first (shared by every leg of the rig: memoised)
            halves = [(origin, v, piles), (v, dest, after)]
            if shared and origin.kind != START:
                halves.reverse()
            found = []
            for i, (a, b, around) in enumerate(halves):
                searched += i == int(shared)
                tr = self.one_word(rig_id, a, b, around, *limits)
                if tr is None:
                    break
                found.append(tr)
            if len(found) < 2:
                continue
            first, second = found if halves[0][0] == origin else found[::-1]
            tr = joined(first, second, model, self.params.step, o, g, piles)
            if tr is not None and (best is None or tr.duration_s < best.duration_s):
                best = tr
        if best is not None:
            self.counters["via"] = self.counters.get("via", 0) + 1
        return best


def detour_order(arr: np.ndarray, o: Pose, g: Pose, positions: int) -> list[tuple[int, float]]:
    """Staging poses (index, straight detour ``|o v| + |v g|`` in m) in order of detour, the poses of the
    ``positions`` nearest positions only."""
    if not len(arr):
        return []
    detour = _detours(arr, o, g)
    out, seen = [], set()
    for k in np.argsort(detour, kind="stable").tolist():
        key = (round(arr[k, 0], 6), round(arr[k, 1], 6))
        if key not in seen:
            if len(seen) >= positions:
                break
            seen.add(key)
        out.append((k, float(detour[k])))
    return out


def lane_poses(arr: np.ndarray, o: Pose, g: Pose, n: int, width: float) -> list[tuple[int, float]]:
    """Staging poses (index, straight detour in m) on the lane behind origin ``o`` (its heading, within
    ``width`` m of the line through it, behind it: reached by backing straight out) or behind
    destination ``g`` (its heading, in line with it: it drives straight on into ``g``), at most ``n`` of
    each, nearest first; in order of detour."""
    if not len(arr):
        return []
    out = []
    for p in (o, g):
        same = np.abs((arr[:, 2] - p.heading + math.pi) % (2 * math.pi) - math.pi) < 1e-6
        dx, dy = arr[:, 0] - p.x, arr[:, 1] - p.y
        along = dx * math.cos(p.heading) + dy * math.sin(p.heading)
        across = -dx * math.sin(p.heading) + dy * math.cos(p.heading)
        idx = np.flatnonzero(same & (along < 0) & (np.abs(across) <= width))
        out += idx[np.argsort(-along[idx], kind="stable")][:n].tolist()
    detour = _detours(arr, o, g)
    return sorted(((k, float(detour[k])) for k in set(out)), key=lambda kv: (kv[1], kv[0]))


def _detours(arr: np.ndarray, o: Pose, g: Pose) -> np.ndarray:
    """Per staging pose (rows x, y, heading): the straight detour ``|o v| + |v g|`` (m)."""
    return np.hypot(arr[:, 0] - o.x, arr[:, 1] - o.y) + np.hypot(g.x - arr[:, 0], g.y - arr[:, 1])
