"""The transition oracle: fastest clear motions between holes, start and park poses.

``Oracle(instance)`` implements :class:`~dp3_cp.motion.api.MotionOracle`. A
query plans in the origin's local frame (:class:`~.planner.LocalPlanner`,
cached by relative pose), samples each candidate word once (cached too), and
checks it in the world (:class:`~.world.CollisionWorld`): fastest first,
first clear one wins, tier by tier. Answers are memoised by (model, origin,
destination, relevant piles). ``table(rig_id)`` builds every neighbour arc of
the bench for the rig's model (shared by the rigs of that model) plus the
rig's start and park arcs, and persists it to ``cache_dir`` keyed by a hash of
the instance, the rig model and the oracle's parameters (see ``store.py``).

While building a table, the queries that share a relative pose met four times
or more (regular benches) are answered together: each candidate's sampling is
placed at all their still unanswered origins at once and tested in one
vectorised world check (same answers as one query at a time, tested). A
transition keeps only its :class:`Word` (the segments it is made of) and its
two poses; its ``path``, ``sweeps`` and ``sweep_times`` are derived from the
word when first read (:class:`LazyTransition`), and transitions of equal words
share one sampling and one set of local hulls, so a table of tens of thousands
of transitions holds a few thousand sampled paths at most.

Before a candidate is sampled it is screened (:meth:`Oracle._screen`): the
middle and last sample of each of its segments are computed directly
(:meth:`Oracle._key_poses`), and the candidate is dropped where they already put
the footprint on the origin pile or outside the fence / on an obstacle (with
1e-6 m of slack, so only what the full test would reject). On bench76 this
spares about nine in ten samplings; the tables are the same.

A rig whose start pose is on a drilled hole (``Rig.start_on_hole``, a re-plan under
execution) leaves its start as from a hole (in reverse, exempt from that pile only while
backing out); every other motion is checked in a world holding that pile as an obstacle
(:meth:`Oracle.world`).

Durations in seconds, lengths in metres, headings in radians.
"""
from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon

from ..geometry import disc_obstacles, footprint, footprint_corners
from ..instance import Instance, Pose, RigModel
from .api import HOLE, PARK, START, Endpoint, Transition, TransitionTable
from . import path as pth
from . import spiral
from .planner import Candidate, LocalPlanner, PlannerParams
from .sweep import hulls as sweep_hulls, piece_bounds, piece_times
from .world import CollisionWorld

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class OracleParams:
    """Settings of the oracle.

    ``margin``: clearance (m) kept from fence, obstacles and piles; ``step``: sample
    spacing (m, <= 0.5; see the note below); ``radius``: neighbour radius (m) of the table's hole arcs (None:
    ``radius_factor`` x the median nearest-hole distance); ``min_arcs``: each hole keeps
    at least this many out-arcs (its nearest holes); ``start_holes`` / ``park_holes``:
    holes nearest to a rig's start / park pose given arcs from start / to park;
    ``max_checks``: candidates checked in the world per tier before giving up on it;
    ``table_max_tier`` / ``table_max_checks``: the same limits while building tables
    (``max_tier`` / ``max_checks`` for single queries); ``coarse_every``: the quick
    rejection test before the full check looks at every k-th sample; ``table_slack_s``:
    a hole-to-hole transition enters the table only if it is at most this much slower
    than the fastest heading pair of its arc (single queries are not pruned);
    ``relpose_step``: grid (m) of the rounded relative poses whose candidates are re-solved
    for poses off the grid that a table meets fewer than four times (0: always plan
    exactly); ``retarget_cache``: how many re-solved (and rounded) candidate samplings are kept;
    ``table_exact_fallback``: while building tables, also plan exactly when no re-solved
    candidate passes (single queries always do).

    The step and the margin: between two samples ``s`` m apart on a turn of radius ``R`` the
    footprint turns by ``s / R`` about the turn's centre, and a corner at ``(a, b)`` from that
    centre (along / across the rig) sweeps a sliver outside both footprints about
    ``(s / R) a b / (a + b)`` deep. For the Pit Viper 311 model (R 9 m, 13 m bit to rear,
    5.6 m wide) the outer rear corner gives 0.17 m at s = 0.25, 0.30 m at 0.45 and 0.34 m at
    0.5 (computed with shapely on dense footprints), all more than the 0.08 m margin, so a
    coarser step is not covered by the margin and 0.25 is kept. What the checks guarantee: with
    a convex fence and no obstacles a footprint pair is inside when its corners are, and the
    sweep between them stays within the corner arcs' sagitta (< 7 mm at 0.5 m) of their hull;
    non-convex fences, obstacles and piles are checked at the samples only (slivers < 0.5 m). On
    bench76, re-testing every table transition on a 10x denser interpolation finds 168 that come
    closer to some pile than ``pile_radius + margin`` (at most 9 mm closer), none within
    ``pile_radius``.
    """

    margin: float = 0.08
    step: float = 0.25
    radius: float | None = None
    radius_factor: float = 1.6
    min_arcs: int = 4
    start_holes: int = 8
    park_holes: int = 8
    max_checks: int = 40
    max_tier: int = 3
    table_max_tier: int = 2
    table_max_checks: int = 20
    coarse_every: int = 8
    table_slack_s: float = 120.0
    relpose_step: float = 1.0
    retarget_cache: int = 4000
    table_exact_fallback: bool = False


class Word:
    """A candidate word of one rig model placed nowhere yet: its segments, and (computed when first
    needed, then kept) its sampling every ``step`` m in the origin's frame, its sweep pieces, their time
    windows and their convex hulls in that frame. Every transition made of the word shares it."""

    __slots__ = ("model", "step", "segments", "path", "bounds", "times", "hull_nverts", "hull_coords")

    def __init__(self, model: RigModel, step: float, segments, path: np.ndarray | None = None):
        self.model, self.step, self.path = model, step, path
        #: a tuple of :class:`~.path.Segment`, or (M, 3) rows gear, alpha (rad), length (m)
        self.segments = segments if isinstance(segments, np.ndarray) else tuple(segments)
        self.bounds = self.times = self.hull_nverts = self.hull_coords = None

    def local_path(self) -> np.ndarray:
        """(N, 5) samples in the origin's frame (bit at (0, 0), heading 0; last sample the word's end)."""
        if self.path is None:
            segs = self.segments
            if isinstance(segs, np.ndarray):  # rows (gear, alpha, length) read from a table file
                segs = tuple(pth.Segment(int(g), float(a), float(ln)) for g, a, ln in segs)
            self.path = pth.sample(segs, self.model, self.step)[0]
        return self.path

    def pieces(self) -> tuple[list[tuple[int, int]], np.ndarray]:
        """Sweep pieces (sample index ranges) and their time windows (K, 2) in s."""
        if self.times is None:
            p = self.local_path()
            self.bounds = piece_bounds(p)
            self.times = piece_times(p, self.bounds)
        return self.bounds, self.times

    def local_hulls(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex counts (K,) and vertices (sum, 2) of the sweep hulls in the origin's frame."""
        if self.hull_coords is None:
            bounds, _ = self.pieces()
            hulls = sweep_hulls(self.local_path(), bounds, self.model)
            self.hull_nverts = shapely.get_num_coordinates(hulls)
            self.hull_coords = shapely.get_coordinates(hulls)
        return self.hull_nverts, self.hull_coords


@dataclass
class LocalPath:
    """A sampled candidate in the origin's frame, with what it reaches (used while planning)."""

    path: np.ndarray
    reach: float  #: m: every footprint lies within this distance of the origin
    origin_clear: bool  #: after the back-out the footprints keep off the origin pile
    word: Word | None  #: the candidate's word, sharing this sampling (None: rejected before sampling)
    used: bool = False  #: some transition was made of it


class Placed:
    """A word placed at an origin pose and ending exactly on the destination pose: derives a transition's
    ``path``, ``sweeps`` and ``sweep_times`` when they are first read (a table keeps only the words)."""

    __slots__ = ("word", "o", "g")

    def __init__(self, word: Word, o: Pose, g: Pose):
        self.word, self.o, self.g = word, o, g

    def derive(self, name: str):
        if name == "path":
            return Oracle._to_world(self.word.local_path(), self.o, self.g)
        if name == "sweep_times":
            return self.word.pieces()[1]
        if name == "sweeps":
            nv, coords = self.ragged()
            ring = np.concatenate([[0], np.cumsum(nv)])
            return tuple(shapely.from_ragged_array(shapely.GeometryType.POLYGON, coords,
                                                   (ring, np.arange(len(nv) + 1))))
        raise AttributeError(name)

    def ragged(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex counts and world vertices of the sweep hulls (the local hulls rotated and moved)."""
        nv, local = self.word.local_hulls()
        c, s = math.cos(self.o.heading), math.sin(self.o.heading)
        return nv, local @ np.array([[c, s], [-s, c]]) + np.array([self.o.x, self.o.y])


class _Derived:
    """Data descriptor for a field of :class:`LazyTransition`: given a :class:`Placed` at construction,
    the value is derived from it on first read and then kept."""

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        d = obj.__dict__
        if self.name not in d:
            d[self.name] = d["_src"].derive(self.name)
        return d[self.name]

    def __set__(self, obj, value) -> None:
        if isinstance(value, Placed):
            obj.__dict__["_src"] = value
            obj.__dict__.pop(self.name, None)
        else:
            obj.__dict__[self.name] = tuple(value) if self.name == "sweeps" else value


class LazyTransition(Transition):
    """A :class:`Transition` whose ``path``, ``sweeps`` and ``sweep_times`` may be given as a
    :class:`Placed` word, derived from it when first read."""

    path = _Derived()
    sweeps = _Derived()
    sweep_times = _Derived()

    @classmethod
    def placed(cls, origin: Endpoint, dest: Endpoint, duration_s: float, length_m: float, cusps: int,
               src: Placed, touches: frozenset[str], avoided: frozenset[str], family: str) -> "LazyTransition":
        """A transition whose path, sweeps and sweep times derive from ``src`` (the fields set directly:
        tables make tens of thousands of these)."""
        tr = object.__new__(cls)
        tr.__dict__.update(origin=origin, dest=dest, duration_s=duration_s, length_m=length_m, cusps=cusps,
                           _src=src, touches=touches, avoided=avoided, family=family)
        return tr


def with_avoided(tr: Transition, avoided: frozenset[str]) -> Transition:
    """The transition with another ``avoided`` set (a lazy one stays lazy)."""
    src = tr.__dict__.get("_src")
    if src is None:
        return replace(tr, avoided=avoided)
    return LazyTransition.placed(tr.origin, tr.dest, tr.duration_s, tr.length_m, tr.cusps, src, tr.touches,
                                 avoided, tr.family)


def sweep_arrays(tr: Transition) -> tuple[np.ndarray, np.ndarray]:
    """Vertex counts (K,) and vertices (sum, 2) of a transition's sweep polygons, without building them
    when they are still lazy."""
    src = tr.__dict__.get("_src")
    if src is not None and "sweeps" not in tr.__dict__:
        return src.ragged()
    polys = np.array(tr.sweeps, dtype=object)
    return shapely.get_num_coordinates(polys), shapely.get_coordinates(polys)


_NO_PATH = np.zeros((0, 5))  #: the path of a candidate rejected before sampling (origin pile, see _origin_blocked)


def _origin_pile_distance(x: np.ndarray, y: np.ndarray, h: np.ndarray, model: RigModel) -> np.ndarray:
    """Distances (m) from the origin hole (0, 0) to the footprints at poses ``(x, y, h)`` of the origin's frame."""
    ch, sh = np.cos(h), np.sin(h)
    u = -x * ch - y * sh
    v = x * sh - y * ch
    du = np.maximum(np.maximum(-model.bit_to_rear - u, u - model.bit_to_front), 0.0)
    dv = np.maximum(np.abs(v) - model.width / 2.0, 0.0)
    return np.hypot(du, dv)


def _wrap(a: float) -> float:
    return (a + math.pi) % TWO_PI - math.pi


class Oracle:
    """Motion oracle of one instance; one planner and collision world per rig model."""

    def __init__(self, instance: Instance, *, cache_dir: str | Path | None = None,
                 params: OracleParams | None = None, planner_params: PlannerParams | None = None):
        self.instance = instance
        self.params = params or OracleParams()
        if not 0 < self.params.step <= 0.5:
            raise ValueError(f"step must be in (0, 0.5] m, got {self.params.step}")
        pp = planner_params or PlannerParams(margin=self.params.margin)
        self.planner_params = replace(pp, margin=self.params.margin)
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self.grid = [math.radians(h) for h in instance.settings.heading_grid_deg()]
        self._planners: dict[str, LocalPlanner] = {}
        self._worlds: dict[tuple[str, str | None], CollisionWorld] = {}
        #: rig id -> start pose, of the rigs starting on a drilled hole (read once: asked per candidate)
        self._start_piles = {r.id: r.start for r in instance.rigs if r.start_on_hole}
        self._local: dict[tuple, LocalPath] = {}  #: fine samplings of candidates, by relative pose
        #: re-solved candidates of off-grid relative poses (bounded, least recently used dropped first)
        self._retargeted: collections.OrderedDict[tuple, tuple] = collections.OrderedDict()
        self._repeated: set[tuple] = set()  #: relative poses a table meets more than once
        self._predicted: collections.OrderedDict[tuple, LocalPath] = collections.OrderedDict()  #: rounded poses
        self._memo: dict[tuple, tuple[Transition | None, int, int, bool]] = {}
        self._endpoint_ok: dict[tuple, bool] = {}
        self._key_memo: tuple | None = None  #: the last word's key samples (see _key_poses)
        self._hole_poses: dict[Endpoint, Pose] = {}
        self._tables: dict[str, TransitionTable] = {}
        self._hole_tables: dict[str, dict] = {}
        self.counters = {"queries": 0, "checks": 0, "local_paths": 0}

    # -- endpoints -----------------------------------------------------------------------
    def pose(self, endpoint: Endpoint) -> Pose:
        if endpoint.kind == HOLE:
            hit = self._hole_poses.get(endpoint)
            if hit is None:  # kept: a table asks for each hole pose tens of times
                t = self.instance.target(endpoint.ref)
                hit = self._hole_poses[endpoint] = Pose(t.x, t.y, self.grid[endpoint.heading])
            return hit
        rig = self.instance.rig(endpoint.ref)
        if endpoint.kind == START:
            return rig.start
        if endpoint.kind == PARK:
            return rig.park
        raise ValueError(f"unknown endpoint kind {endpoint.kind!r}")

    def footprint(self, endpoint: Endpoint, rig_id: str) -> Polygon:
        return footprint(self.pose(endpoint), self.instance.model_of(rig_id))

    def hole_endpoints(self, target_id: str) -> list[Endpoint]:
        """The endpoints of a hole for its allowed headings."""
        allowed = self.instance.allowed_headings_deg(target_id)
        out = []
        for k, h in enumerate(self.instance.settings.heading_grid_deg()):
            if any(abs(_wrap(math.radians(h - a))) < 1e-9 for a in allowed):
                out.append(Endpoint.hole(target_id, k))
        return out

    def model_of(self, rig_id: str) -> RigModel:
        return self.instance.model_of(rig_id)

    def planner(self, model: RigModel) -> LocalPlanner:
        if model.name not in self._planners:
            self._planners[model.name] = LocalPlanner(model, self.planner_params)
        return self._planners[model.name]

    def start_piles(self) -> dict[str, Pose]:
        """The start poses of the rigs that start on a drilled hole (``Rig.start_on_hole``), by rig id:
        the pile of each is there from the start."""
        return dict(self._start_piles)

    def leaves_pile(self, origin: Endpoint) -> bool:
        """A motion from ``origin`` leaves a pile in reverse: a hole, or the start of a rig starting on one."""
        return origin.is_hole or (origin.kind == START and self.instance.rig(origin.ref).start_on_hole)

    def world(self, model: RigModel, spare: str | None = None) -> CollisionWorld:
        """The collision world of ``model``: the instance's fence and obstacles plus the piles of the rigs
        that start on a hole (:meth:`start_piles`, as polygons circumscribing their discs), but for the
        pile of rig ``spare`` (its own start: the origin-pile test of a leaving motion checks that one)."""
        key = (model.name, spare)
        if key not in self._worlds:
            inst = self.instance
            piles = {rid: p for rid, p in self._start_piles.items() if rid != spare}
            if piles:
                extra = tuple(ring for rid, p in sorted(piles.items())
                              for ring in disc_obstacles([p.x], [p.y], self.instance.model_of(rid).pile_radius))
                inst = replace(inst, obstacles=tuple(inst.obstacles) + extra)
            self._worlds[key] = CollisionWorld(inst, model, self.params.margin)
        return self._worlds[key]

    def _world_from(self, model: RigModel, origin: Endpoint) -> CollisionWorld:
        """The world a motion from ``origin`` is checked in (its own start pile spared, see :meth:`world`)."""
        spare = origin.ref if origin.kind == START and origin.ref in self._start_piles else None
        return self.world(model, spare)

    def endpoint_ok(self, endpoint: Endpoint, model: RigModel) -> bool:
        """The footprint standing on the endpoint is inside the fence and off the obstacles (with margin)."""
        key = (model.name, endpoint)
        if key not in self._endpoint_ok:
            p = self.pose(endpoint)
            world = self._world_from(model, endpoint)
            self._endpoint_ok[key] = bool(world.footprints_ok([p.x], [p.y], [p.heading])[0])
        return self._endpoint_ok[key]

    def dwell_touches(self, endpoint: Endpoint, model: RigModel) -> frozenset[str]:
        p = self.pose(endpoint)
        return self.world(model).dwell_touches(p.x, p.y, p.heading, endpoint.ref)

    # -- single transitions ------------------------------------------------------------------
    def transition(self, rig_id: str, origin: Endpoint, dest: Endpoint,
                   piles: frozenset[str] = frozenset()) -> Transition | None:
        """Fastest clear motion found from ``origin`` to ``dest`` avoiding ``piles`` (target ids), or None."""
        model = self.model_of(rig_id)
        piles = frozenset(piles) - {origin.ref if origin.is_hole else "", dest.ref if dest.is_hole else ""}
        base = self._plan(model, origin, dest, frozenset(), self.params.max_tier)
        if not piles:
            return base
        if base is not None and not (base.touches & piles):
            return with_avoided(base, piles)
        return self._plan(model, origin, dest, piles, self.params.max_tier)

    def _plan(self, model: RigModel, origin: Endpoint, dest: Endpoint, avoid: frozenset[str],
              max_tier: int, max_checks: int | None = None, exact_fallback: bool = True) -> Transition | None:
        key = (model.name, origin, dest, avoid)
        hit = self._memo.get(key)
        # tiers are searched in order, so a transition found is the answer of every deeper query,
        # and a failure stands for the tiers it searched
        max_checks = max_checks or self.params.max_checks
        if hit is not None and (hit[0] is not None or (hit[1] >= max_tier and hit[2] >= max_checks
                                                       and hit[3] >= exact_fallback)):
            return hit[0]
        self.counters["queries"] += 1
        result = None
        if origin != dest and self.endpoint_ok(origin, model) and self.endpoint_ok(dest, model):
            result = self._search(model, origin, dest, avoid, max_tier, max_checks, exact_fallback)
        self._memo[key] = (result, max_tier, max_checks, exact_fallback)
        return result

    def _search(self, model: RigModel, origin: Endpoint, dest: Endpoint, avoid: frozenset[str],
                max_tier: int, max_checks: int, exact_fallback: bool = True) -> Transition | None:
        """Fastest clear candidate, tier by tier.

        When a hole-to-hole relative pose is not on the ``relpose_step`` grid (jittered benches), the
        candidates of the rounded pose are tried first: each one whose sampling (placed at the
        origin) looks clear is re-solved exactly for the true pose (same prefix, gear, spiral
        scales and winding) and checked exactly. Only if none passes, and ``exact_fallback``,
        are the exact candidates of the true pose planned and checked.
        """
        o, g = self.pose(origin), self.pose(dest)
        c, s = math.cos(o.heading), math.sin(o.heading)
        dx, dy = g.x - o.x, g.y - o.y
        goal = (c * dx + s * dy, -s * dx + c * dy, _wrap(g.heading - o.heading))
        leave = self.leaves_pile(origin)
        world = self._world_from(model, origin)
        planner = self.planner(model)
        ctx = (model, origin, dest, o, g, avoid, np.array(sorted(world.index[a] for a in avoid if a in world.index),
                                                           dtype=int), tuple(e.ref for e in (origin, dest) if e.is_hole))
        q = self.params.relpose_step
        qgoal = (round(goal[0] / q) * q, round(goal[1] / q) * q, goal[2]) if q else goal
        # start and park poses are one of a kind: their motions are planned exactly (a rounded pose's
        # candidates would be shared with nothing)
        on_grid = math.hypot(qgoal[0] - goal[0], qgoal[1] - goal[1]) < 1e-4 or \
            self._relkey(goal, leave) in self._repeated or not (origin.is_hole and dest.is_hole)
        if not on_grid:
            qkey = (model.name, round(qgoal[0], 4), round(qgoal[1], 4), round(qgoal[2], 6), leave)
            for tier in range(1, max_tier + 1):
                for idx, cq in enumerate(planner.iter_candidates(qgoal, leave, tier, max_checks)):
                    lpq = self._lru_get(self._predicted, (qkey, tier, idx))
                    if lpq is None:
                        lpq = self._lru_put(self._predicted, (qkey, tier, idx),
                                            self._sample_local(model, qgoal, leave, cq, self.params.step))
                    if not lpq.origin_clear:
                        continue
                    if not world.path_ok(self._to_world(lpq.path[::self.params.coarse_every], o, g)):
                        continue
                    rkey = (model.name, round(goal[0], 4), round(goal[1], 4), round(goal[2], 6), leave, tier, idx)
                    hit = self._lru_get(self._retargeted, rkey)
                    if hit is None:
                        cand = planner.retarget(cq, goal)
                        lp = None if cand is None else self._sample_local(model, goal, leave, cand,
                                                                          self.params.step)
                        hit = self._lru_put(self._retargeted, rkey, (cand, lp))
                    cand, lp = hit
                    if cand is None:
                        continue
                    tr = self._accept(ctx, lp, cand, full_prefilter=True, shared=False)
                    if tr is not None:
                        return tr
            if not exact_fallback:
                return None
            gkey = (model.name, round(goal[0], 4), round(goal[1], 4), round(goal[2], 6), leave, "exact")
        else:
            gkey = (model.name, round(goal[0], 4), round(goal[1], 4), round(goal[2], 6), leave)
        for tier in range(1, max_tier + 1):
            for idx, cand in enumerate(planner.iter_candidates(goal, leave, tier, max_checks)):
                if self._screen(model, gkey, tier, idx, cand, leave, np.array([o.x]), np.array([o.y]),
                                np.array([o.heading]), world)[0]:
                    continue
                lp = self._cached_local(model, gkey, goal, leave, tier, idx, cand)
                tr = self._accept(ctx, lp, cand, full_prefilter=True)
                if tr is not None:
                    return tr
        return None

    def _plan_group(self, model: RigModel, members: list[tuple[Endpoint, Endpoint, tuple]], max_tier: int,
                    max_checks: int, exact_fallback: bool) -> None:
        """Answer (into the memo) hole-to-hole queries ``(origin, dest, relative goal)`` that share one
        repeated relative pose, with no piles to avoid: the same answers as :meth:`_plan` one by one
        (candidates fastest first, tier by tier, the first clear one wins), but each candidate's
        sampling is placed at all still unanswered origins and tested in the world at once."""
        todo = [(a, b, goal) for a, b, goal in members
                if not self._memo.get((model.name, a, b, frozenset())) and a != b
                and self.endpoint_ok(a, model) and self.endpoint_ok(b, model)]
        if not todo:
            return
        world, planner = self.world(model), self.planner(model)
        goal0 = todo[0][2]
        gkey = (model.name, round(goal0[0], 4), round(goal0[1], 4), round(goal0[2], 6), True)
        poses = [(self.pose(a), self.pose(b)) for a, b, _ in todo]
        ox = np.array([o.x for o, _ in poses])
        oy = np.array([o.y for o, _ in poses])
        oh = np.array([o.heading for o, _ in poses])
        gx = np.array([g.x for _, g in poses])
        gy = np.array([g.y for _, g in poses])
        gh = np.array([g.heading for _, g in poses])
        c, s = np.cos(oh)[:, None], np.sin(oh)[:, None]
        rel = np.array([goal for _, _, goal in todo])  # each destination in its origin's frame
        excl = np.array([(world.index.get(a.ref, -1), world.index.get(b.ref, -1)) for a, b, _ in todo])
        left = np.arange(len(todo))
        self.counters["queries"] += len(todo)
        for tier in range(1, max_tier + 1):
            if not len(left):  # every member answered: the deeper tiers' candidates are not needed
                break
            for idx, cand in enumerate(planner.iter_candidates(goal0, True, tier, max_checks)):
                if not len(left):
                    break
                sub = left[~self._screen(model, gkey, tier, idx, cand, True, ox[left], oy[left], oh[left])]
                if not len(sub):
                    continue
                lp = self._cached_local(model, gkey, goal0, True, tier, idx, cand)
                if not lp.origin_clear:
                    continue
                lx, ly, lh = lp.path[:, 1], lp.path[:, 2], lp.path[:, 3]
                cl, sl = c[sub], s[sub]
                x = ox[sub, None] + cl * lx - sl * ly  # the placements of _to_world, all at once
                y = oy[sub, None] + sl * lx + cl * ly
                h = oh[sub, None] + lh
                x[:, -1], y[:, -1] = gx[sub], gy[sub]
                h[:, -1] += (gh[sub] - h[:, -1] + math.pi) % TWO_PI - math.pi
                self.counters["checks"] += len(sub)
                ok = world.paths_ok_many(x, y, h, self.params.coarse_every)
                if not ok.any():
                    continue
                rows = sub[ok]
                touches = world.touched_many(lp.path, ox[rows], oy[rows], oh[rows], rel[rows], lp.reach,
                                             excl[rows])
                lp.used = True
                for k, tch in zip(rows.tolist(), touches):
                    a, b, _ = todo[k]
                    src = Placed(lp.word, *poses[k])
                    tr = LazyTransition.placed(a, b, cand.duration_s, cand.length_m, cand.cusps, src, tch,
                                               frozenset(), cand.family)
                    self._memo[(model.name, a, b, frozenset())] = (tr, max_tier, max_checks, exact_fallback)
                left = left[~np.isin(left, rows)]
        for k in left.tolist():
            a, b, _ = todo[k]
            self._memo[(model.name, a, b, frozenset())] = (None, max_tier, max_checks, exact_fallback)

    def _lru_get(self, cache: collections.OrderedDict, key):
        hit = cache.get(key)
        if hit is not None:
            cache.move_to_end(key)
        return hit

    def _lru_put(self, cache: collections.OrderedDict, key, value):
        cache[key] = value
        if len(cache) > self.params.retarget_cache:
            cache.popitem(last=False)
        return value

    @staticmethod
    def _relkey(goal, leave: bool) -> tuple:
        return (round(goal[0], 4), round(goal[1], 4), round(goal[2], 6), leave)

    def _relative(self, origin: Endpoint, dest: Endpoint) -> tuple[float, float, float]:
        o, g = self.pose(origin), self.pose(dest)
        c, s = math.cos(o.heading), math.sin(o.heading)
        dx, dy = g.x - o.x, g.y - o.y
        return (c * dx + s * dy, -s * dx + c * dy, _wrap(g.heading - o.heading))

    def _cached_local(self, model: RigModel, gkey: tuple, goal, leave: bool, tier: int, idx: int,
                      cand: Candidate) -> LocalPath:
        key = (gkey, tier, idx)
        lp = self._local.get(key)
        if lp is None:
            lp = self._local[key] = self._sample_local(model, goal, leave, cand, self.params.step)
        return lp

    def _accept(self, ctx, lp: LocalPath, cand: Candidate, full_prefilter: bool,
                shared: bool = True) -> Transition | None:
        """The transition of a sampled candidate if it keeps clear of everything, else None."""
        model, origin, dest, o, g, avoid, avoid_idx, exclude = ctx
        if not lp.origin_clear:
            return None
        world = self._world_from(model, origin)
        # quick rejection on every k-th sample (exact poses), then the full test
        if full_prefilter and not world.path_ok(self._to_world(lp.path[::self.params.coarse_every], o, g)):
            return None
        self.counters["checks"] += 1
        wpath = self._to_world(lp.path, o, g)
        if len(avoid_idx):
            near = avoid_idx[np.hypot(world.tx[avoid_idx] - o.x, world.ty[avoid_idx] - o.y)
                             < lp.reach + world.touch_dist]
            if len(near) and world.hole_distances(wpath, near).min() < world.touch_dist:
                return None
        if not world.path_ok(wpath[world.bits_unclear(wpath)]):
            return None
        touches = world.touched(wpath, lp.reach, exclude)
        lp.used = True
        # a shared sampling (a relative pose met again and again) serves every transition made of it;
        # a re-solved one is not kept: its path is sampled again if some caller reads it
        word = lp.word if shared else Word(model, self.params.step, cand.segments)
        src = Placed(word, o, g)
        return LazyTransition.placed(origin, dest, cand.duration_s, cand.length_m, cand.cusps, src, touches,
                                     avoid, cand.family)

    def _sample_local(self, model: RigModel, goal, leave: bool, cand: Candidate, step: float) -> LocalPath:
        """A candidate sampled every ``step`` m in the origin's frame, with its reach and origin-pile test."""
        if leave and self._origin_blocked(model, cand, step):
            return LocalPath(_NO_PATH, 0.0, False, None)
        self.counters["local_paths"] += 1
        # sampled without snapping the end to the goal: the world placement snaps it (see _to_world),
        # and a word read back from a table file is sampled the same way
        path, seg_of = pth.sample(cand.segments, model, step)
        r_fp = math.hypot(max(model.bit_to_front, model.bit_to_rear) + self.params.margin,
                          model.width / 2 + self.params.margin)
        reach = float(np.hypot(path[:, 1], path[:, 2]).max() + r_fp)
        origin_clear = True
        if leave:
            after = seg_of >= cand.exempt_segments
            first = int(np.argmax(after)) if after.any() else len(path)
            rest = path[first:]
            if len(rest):
                d = _origin_pile_distance(rest[:, 1], rest[:, 2], rest[:, 3], model)
                origin_clear = bool(d.min() >= model.pile_radius + self.params.margin - 1e-9)
        return LocalPath(path, reach, origin_clear, Word(model, step, cand.segments, path))

    def _key_poses(self, cand: Candidate, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The middle and the last sample (at ``step`` m, where :func:`~.path.sample` puts them) of each
        segment of a word, computed directly (segment end poses and :func:`~.spiral.points_at`, no sampling):
        segment indices and local poses ``x, y`` (m), ``h`` (rad). They agree with the sampled ones to
        ~1e-11 m, so a test that fails on them with 1e-6 m of slack fails on the sampling too. The last
        word's answer is kept (the origin-pile and the world tests of one candidate follow each other)."""
        memo = self._key_memo
        if memo is not None and memo[0] is cand.segments and memo[1] == step:
            return memo[2]
        segs = pth.clean(cand.segments)
        ks, ss = [], []
        for k, sg in enumerate(segs):  # the sample indices of path.sample: s_j = L j / n, j = 1..n
            n = max(1, math.ceil(sg.length / step - 1e-9))
            for j in sorted({(n + 1) // 2, n}):
                ks.append(k)
                ss.append(sg.length * j / n)
        nseg = len(segs)
        al = np.array([sg.alpha for sg in segs])
        ln = np.array([sg.length for sg in segs])
        gear = np.array([sg.gear for sg in segs], float)
        kk, sj = np.array(ks, dtype=int), np.array(ss)
        # each segment's end in its own start frame, then the key samples, in one quadrature
        px, py = spiral.points_at(np.concatenate([al, al[kk]]), np.concatenate([ln, ln[kk]]),
                                  np.concatenate([ln, sj]))
        starts = np.empty((nseg, 3))
        x = y = h = 0.0
        for k, (ox, oy) in enumerate(zip(px[:nseg].tolist(), py[:nseg].tolist())):
            starts[k] = x, y, h
            c, s = math.cos(h), math.sin(h)
            x, y, h = x + gear[k] * (c * ox - s * oy), y + gear[k] * (s * ox + c * oy), h + al[k]
        px, py = px[nseg:], py[nseg:]
        st = starts[kk]
        c, s = np.cos(st[:, 2]), np.sin(st[:, 2])
        out = (kk, st[:, 0] + gear[kk] * (c * px - s * py), st[:, 1] + gear[kk] * (s * px + c * py),
               st[:, 2] + spiral.heading(al[kk], ln[kk], sj))
        self._key_memo = (cand.segments, step, out)
        return out

    def _screen(self, model: RigModel, gkey: tuple, tier: int, idx: int, cand: Candidate, leave: bool,
                ox: np.ndarray, oy: np.ndarray, oh: np.ndarray, world: CollisionWorld | None = None) -> np.ndarray:
        """Per origin (R,): the candidate is sure to fail there, known before sampling it (the origin pile,
        remembered in the local cache, then the world at its key samples). Nothing is known of a
        candidate sampled already: its full tests decide."""
        key = (gkey, tier, idx)
        if key in self._local:
            return np.zeros(len(ox), bool)
        if leave and self._origin_blocked(model, cand, self.params.step):
            self._local[key] = LocalPath(_NO_PATH, 0.0, False, None)
            return np.ones(len(ox), bool)
        return self._world_blocked(model, cand, ox, oy, oh, world)

    def _origin_blocked(self, model: RigModel, cand: Candidate, step: float) -> bool:
        """Quick exact rejection before sampling: True when the middle or the last sample of some segment
        after the back-out puts the footprint on the origin pile (see :meth:`_key_poses`): a word rejected
        here is one the sampled test of :meth:`_sample_local` rejects too; on bench76 this spares about
        10 000 of 17 000 samplings."""
        if cand.exempt_segments >= len(pth.clean(cand.segments)):
            return False
        k, x, y, h = self._key_poses(cand, step)
        after = k >= cand.exempt_segments
        d = _origin_pile_distance(x[after], y[after], h[after], model)
        return bool(d.min() < model.pile_radius + self.params.margin - 1e-6)

    def _world_blocked(self, model: RigModel, cand: Candidate, ox: np.ndarray, oy: np.ndarray,
                       oh: np.ndarray, world: CollisionWorld | None = None) -> np.ndarray:
        """Quick exact rejection before sampling, per origin pose (R,): the word placed there leaves the
        fence or meets an obstacle at one of its key samples (:meth:`_key_poses`, the last one left out:
        placements end exactly on the destination), so the full world test rejects it too."""
        _, lx, ly, lh = self._key_poses(cand, self.params.step)
        lx, ly, lh = lx[:-1], ly[:-1], lh[:-1]
        c, s = np.cos(oh)[:, None], np.sin(oh)[:, None]
        return (world or self.world(model)).poses_surely_blocked(ox[:, None] + c * lx - s * ly, oy[:, None] + s * lx + c * ly,
                                                      oh[:, None] + lh)

    @staticmethod
    def _to_world(local: np.ndarray, o: Pose, g: Pose) -> np.ndarray:
        c, s = math.cos(o.heading), math.sin(o.heading)
        out = local.copy()
        out[:, 1] = o.x + c * local[:, 1] - s * local[:, 2]
        out[:, 2] = o.y + s * local[:, 1] + c * local[:, 2]
        out[:, 3] = o.heading + local[:, 3]
        out[-1, 1], out[-1, 2] = g.x, g.y
        out[-1, 3] = out[-1, 3] + _wrap(g.heading - out[-1, 3])
        return out

    # -- tables ----------------------------------------------------------------------------
    def neighbour_radius(self) -> float:
        """Neighbour radius (m) of the hole arcs: the parameter, else a multiple of the median spacing."""
        if self.params.radius is not None:
            return float(self.params.radius)
        xy = np.array([(t.x, t.y) for t in self.instance.targets])
        if len(xy) < 2:
            return 0.0
        from sklearn.neighbors import NearestNeighbors
        d, _ = NearestNeighbors(n_neighbors=2).fit(xy).kneighbors(xy)
        return float(self.params.radius_factor * np.median(d[:, 1]))

    def hole_arcs(self) -> list[tuple[str, str]]:
        """Ordered hole pairs (i, j) of the table: within the radius, and each hole's nearest ``min_arcs``."""
        from sklearn.neighbors import NearestNeighbors
        ts = self.instance.targets
        xy = np.array([(t.x, t.y) for t in ts])
        if len(ts) < 2:
            return []
        nn = NearestNeighbors().fit(xy)
        _, within = nn.radius_neighbors(xy, radius=self.neighbour_radius())
        k = min(self.params.min_arcs + 1, len(ts))
        _, nearest = nn.kneighbors(xy, n_neighbors=k)
        pairs: set[tuple[int, int]] = set()
        for i in range(len(ts)):
            for j in list(within[i]) + list(nearest[i]):
                if i != j:
                    pairs.add((i, int(j)))
                    pairs.add((int(j), i))
        return [(ts[i].id, ts[j].id) for i, j in sorted(pairs)]

    def _nearest_holes(self, pose: Pose, n: int) -> list[str]:
        ts = self.instance.targets
        d = np.array([math.hypot(t.x - pose.x, t.y - pose.y) for t in ts])
        return [ts[k].id for k in np.argsort(d, kind="stable")[:n]]

    def fan(self, rig_id: str, origin: Endpoint) -> list[Transition]:
        """The transitions of the table's arcs out of one endpoint (planned directly, no full table)."""
        model = self.model_of(rig_id)
        rig = self.instance.rig(rig_id)
        if origin.is_hole:
            dests = [j for i, j in self.hole_arcs() if i == origin.ref]
            eps = [e for j in dests for e in self.hole_endpoints(j)]
            if origin.ref in self._nearest_holes(rig.park, self.params.park_holes):
                eps.append(Endpoint.park(rig_id))
        else:
            eps = [e for t in self._nearest_holes(rig.start, self.params.start_holes) for e in self.hole_endpoints(t)]
            eps.append(Endpoint.park(rig_id))
        out = [self._plan(model, origin, e, frozenset(), self.params.table_max_tier, self.params.table_max_checks)
               for e in eps]
        return [t for t in out if t is not None]

    def table(self, rig_id: str) -> TransitionTable:
        """Transitions for the rig's model between neighbour holes, plus its start and park arcs.

        The hole part is built once per rig model (memory) and, with ``cache_dir``, read
        from / written to disk; ``stats`` tells the counts and whether it came from a cache.
        """
        if rig_id in self._tables:
            return self._tables[rig_id]
        from . import store
        model = self.model_of(rig_id)
        t0 = time.perf_counter()
        hole_part = self._hole_tables.get(model.name)
        from_disk = 0.0
        if hole_part is None:
            hole_part = store.load_hole_part(self, model) if self.cache_dir else None
            if hole_part is None:
                hole_part = self._build_hole_part(model)
                if self.cache_dir:
                    store.save_hole_part(self, model, hole_part)
            else:
                from_disk = 1.0
            self._hole_tables[model.name] = hole_part
        rig_part = store.load_rig_part(self, rig_id) if self.cache_dir else None
        if rig_part is None:
            rig_part = self._build_rig_part(rig_id)
            if self.cache_dir:
                store.save_rig_part(self, rig_id, rig_part)
        transitions = dict(hole_part["transitions"])
        transitions.update(rig_part["transitions"])
        stats = dict(hole_part["stats"])
        stats.update(rig_part["stats"])
        stats["wall_s"] = time.perf_counter() - t0
        stats["hole_part_from_disk"] = from_disk
        table = TransitionTable(model.name, transitions, dict(hole_part["dwell"]), stats)
        self._tables[rig_id] = table
        return table

    def _build_hole_part(self, model: RigModel) -> dict:
        t0 = time.perf_counter()
        arcs = self.hole_arcs()
        eps = {t.id: [e for e in self.hole_endpoints(t.id) if self.endpoint_ok(e, model)]
               for t in self.instance.targets}
        # relative poses met four times or more (regular patterns) are planned exactly and cached;
        # the others (jitter) are answered from the rounded pose's candidates
        queries = [(a, b, self._relative(a, b)) for i, j in arcs for a in eps[i] for b in eps[j]]
        rkeys = [self._relkey(goal, True) for _, _, goal in queries]
        counts = collections.Counter(rkeys)
        self._repeated |= {k for k, n in counts.items() if n >= 4}
        transitions: dict = {}
        tried = pruned = 0
        # queries of one repeated relative pose are answered together (one world test of each candidate
        # for all their origins at once); the others one by one
        groups: dict[tuple, list] = collections.defaultdict(list)
        for q, k in zip(queries, rkeys):
            if k in self._repeated:
                groups[k].append(q)
        for members in groups.values():
            self._plan_group(model, members, self.params.table_max_tier, self.params.table_max_checks,
                             self.params.table_exact_fallback)
        for i, j in arcs:
            found = []
            for a in eps[i]:
                for b in eps[j]:
                    tried += 1
                    tr = self._plan(model, a, b, frozenset(), self.params.table_max_tier,
                                    self.params.table_max_checks, self.params.table_exact_fallback)
                    if tr is not None:
                        found.append(tr)
            if found:  # heading pairs far slower than the arc's best are left out of the table
                cap = min(t.duration_s for t in found) + self.params.table_slack_s
                for tr in found:
                    if tr.duration_s <= cap:
                        transitions[(tr.origin, tr.dest)] = tr
                    else:
                        pruned += 1
                        self._memo.pop((model.name, tr.origin, tr.dest, frozenset()), None)
        dwell = {e: self.dwell_touches(e, model) for es in eps.values() for e in es}
        # keep only the local paths some transition was made of (the others were rejected)
        self._local = {k: lp for k, lp in self._local.items() if lp.used}
        stats = {"arcs": float(len(arcs)), "pairs_tried": float(tried), "feasible": float(len(transitions)),
                 "pruned_slow": float(pruned),
                 "build_s": time.perf_counter() - t0,
                 "endpoints": float(sum(len(v) for v in eps.values()))}
        return {"transitions": transitions, "dwell": dwell, "stats": stats}

    def _build_rig_part(self, rig_id: str) -> dict:
        t0 = time.perf_counter()
        model = self.model_of(rig_id)
        rig = self.instance.rig(rig_id)
        s, p = Endpoint.start(rig_id), Endpoint.park(rig_id)
        pairs: list[tuple[Endpoint, Endpoint]] = [(s, p)]
        for tid in self._nearest_holes(rig.start, self.params.start_holes):
            pairs += [(s, e) for e in self.hole_endpoints(tid)]
        for tid in self._nearest_holes(rig.park, self.params.park_holes):
            pairs += [(e, p) for e in self.hole_endpoints(tid)]
        transitions = {}
        for a, b in pairs:
            tr = self._plan(model, a, b, frozenset(), self.params.max_tier)
            if tr is not None:
                transitions[(a, b)] = tr
        self._local = {k: lp for k, lp in self._local.items() if lp.used}
        return {"transitions": transitions,
                "stats": {"rig_pairs_tried": float(len(pairs)), "rig_feasible": float(len(transitions)),
                          "rig_build_s": time.perf_counter() - t0}}
