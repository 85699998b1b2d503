"""The transition oracle: fastest clear motions between holes, start and park poses.

``Oracle(instance)`` implements :class:`~dp3_cp.motion.api.MotionOracle`. A
query plans in the origin's local frame (:class:`~.planner.LocalPlanner`),
screens its candidate words before sampling them (:mod:`.screen`: the
footprint at a few exact poses of each word already on the origin pile or
outside the fence / on an obstacle), samples the others and checks them in
the world (:class:`~.world.CollisionWorld`): fastest first, first clear one
wins, tier by tier. Answers are memoised by (model, origin, destination,
relevant piles). Tables are built by :class:`~.tables.TableBuilder` (a mixin)
and persisted by :mod:`.store`; transitions keep only their word
(:class:`~.lazy.LazyTransition`).

A single query whose hole-to-hole relative pose is off the ``relpose_step`` grid
(and not met by a table's repeated poses) tries the candidates of the rounded
pose first, each re-solved exactly for the true pose and checked exactly, then
(``exact_fallback``) the exact candidates. Tables plan every query exactly.

A rig whose start pose is on a drilled hole (``Rig.start_on_hole``, a re-plan under
execution) leaves its start as from a hole (in reverse, exempt from that pile only while
backing out); every other motion is checked in a world holding that pile as an obstacle
(:meth:`Oracle.world`).

Data flows one way: ``api`` (types) < ``lazy`` (placed words) < ``store`` (cache)
< ``tables``, ``via`` (staging poses) < ``oracle``.

Durations in seconds, lengths in metres, headings in radians.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np
from shapely.geometry import Polygon

from ..geometry import disc_obstacles, footprint
from ..instance import Instance, Pose, RigModel
from .api import HOLE, PARK, START, Endpoint, Transition, TransitionTable
from . import path as pth
from . import screen
from .lazy import (LazyTransition, LocalPath, Placed, Word, sweep_arrays, to_world,  # noqa: F401 (re-exported)
                   with_avoided, wrap as _wrap)
from .planner import Candidate, LocalPlanner, PlannerParams
from .tables import TableBuilder
from .via import VIA, ViaMotions
from .world import CollisionWorld

TWO_PI = 2.0 * math.pi
_NO_PATH = np.zeros((0, 5))  #: the path of a candidate rejected before sampling (origin pile)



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
    candidate passes (single queries always do); ``via_positions``: staging positions (nearest to a
    straight detour first, every heading at each) a start or park leg with no one-word motion is tried
    through, and staging poses per lane for a move between far holes (:mod:`.via`; 0: none);
    ``via_tries``: staging poses whose own half is searched per such query at most.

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
    via_positions: int = 6
    via_tries: int = 8



class Oracle(TableBuilder, ViaMotions):
    """Motion oracle of one instance; one planner and collision world per rig model."""

    def __init__(self, instance: Instance, *, cache_dir: str | Path | None = None,
                 params: OracleParams | None = None, planner_params: PlannerParams | None = None,
                 progress: Callable[[int, int], None] | None = None, workers: int = 1):
        """``progress``: called as ``progress(done, total)`` (queries of the table being built) at least every
        half second of building and once when a table is complete. ``workers``: processes that build
        the tables (the same tables as one)."""
        self.instance = instance
        self.progress = progress
        self.workers = max(1, int(workers))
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
        self._radius: float | None = None  #: the tables' neighbour radius (m), once computed
        self._staging: dict[str, tuple] = {}  #: rig id -> its staging poses (:mod:`.via`)
        self._via_memo: dict[tuple, Transition | None] = {}  #: motions through staging poses, by query
        self._hole_poses: dict[Endpoint, Pose] = {}
        self._tables: dict[str, TransitionTable] = {}
        self._hole_tables: dict[str, dict] = {}  #: model name -> hole part of its table
        self._rig_parts: dict[str, dict] = {}  #: rig id -> start and park legs of its table
        self.counters = {"queries": 0, "checks": 0, "local_paths": 0}
        self._done, self._total, self._told = 0, 0, 0.0  #: queries of the table being built (progress)
        #: no new hole-to-hole table query starts after this (``time.monotonic()`` s; None: never cut)
        self.table_deadline: float | None = None

    # -- endpoints -----------------------------------------------------------------------
    def pose(self, endpoint: Endpoint) -> Pose:
        if endpoint.kind == HOLE:
            hit = self._hole_poses.get(endpoint)
            if hit is None:  # kept: a table asks for each hole pose tens of times
                t = self.instance.target(endpoint.ref)
                hit = self._hole_poses[endpoint] = Pose(t.x, t.y, self.grid[endpoint.heading])
            return hit
        if endpoint.kind == VIA:
            return self.via_pose(endpoint)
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
        """Fastest clear motion found from ``origin`` to ``dest`` avoiding ``piles`` (target ids), or None. A start
        or park leg, or a move between far holes, with no motion of one word may go through a staging pose
        (:mod:`.via`)."""
        piles = frozenset(piles) - {e.ref for e in (origin, dest) if e.is_hole}
        tr = self.one_word(rig_id, origin, dest, piles)
        return tr if tr is not None else self.via_motion(rig_id, origin, dest, piles)

    def one_word(self, rig_id: str, origin: Endpoint, dest: Endpoint, piles: frozenset[str] = frozenset(),
                 max_tier: int | None = None, max_checks: int | None = None) -> Transition | None:
        """:meth:`transition` without staging poses: the fastest clear motion of one word, or None, within
        ``max_tier`` and ``max_checks`` (default: the single-query limits). The one planned with no piles
        when it touches none of them, else one planned around them; None at once when there is none with no
        piles (the search around piles tries the same candidates in the same order, each against more)."""
        model = self.model_of(rig_id)
        piles = frozenset(piles) - {e.ref for e in (origin, dest) if e.is_hole}
        tier, checks = max_tier or self.params.max_tier, max_checks or self.params.max_checks
        base = self._plan(model, origin, dest, frozenset(), tier, checks)
        if base is None or not piles:
            return base
        if not (base.touches & piles):
            return with_avoided(base, piles)
        return self._plan(model, origin, dest, piles, tier, checks)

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
                    if not world.path_ok(to_world(lpq.path[::self.params.coarse_every], o, g)):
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
            tr = self._exact_tier(ctx, goal, planner._tier_list(goal, leave, tier), tier, max_checks, gkey)
            if tr is not None:
                return tr
        return None

    def _exact_tier(self, ctx, goal, lst, tier: int, max_checks: int, gkey: tuple | None) -> Transition | None:
        """The first clear one of the first ``max_checks`` candidates of one tier list, or None. Words the
        screen rejects (:class:`~.screen.TierScreen`) are not sampled; the others are sampled (kept in the
        local cache under ``gkey``, or not kept when None: a pose met once) and checked exactly."""
        model, origin, o = ctx[0], ctx[1], ctx[3]
        leave = self.leaves_pile(origin)
        scr = self._tier_screen(model, lst, leave)
        blocked = None
        for idx in range(max_checks):
            j = lst.index(idx)
            if j is None:
                return None
            if scr.origin[j]:
                continue
            if blocked is None:
                blocked = scr.world_blocked(self._world_from(model, origin), o.x, o.y, o.heading)
            if blocked[j]:
                continue
            cand = lst.get(idx)
            if gkey is None:
                lp = self._sample_local(model, goal, leave, cand, self.params.step, screened=bool(scr.has_tail[j]))
            else:
                lp = self._cached_local(model, gkey, goal, leave, tier, idx, cand, bool(scr.has_tail[j]))
            tr = self._accept(ctx, lp, cand, full_prefilter=True, shared=gkey is not None)
            if tr is not None:
                return tr
        return None

    def _tier_screen(self, model: RigModel, lst, leave: bool) -> screen.TierScreen:
        screen.screen_lists([lst], model, self.params.step, model.pile_radius + self.params.margin, leave)
        return lst.screen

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
            lst = planner._tier_list(goal0, True, tier)
            scr = self._tier_screen(model, lst, True)
            for idx in range(max_checks):
                j = lst.index(idx)
                if j is None or not len(left):
                    break
                if scr.origin[j]:
                    continue
                sub = left[~scr.world_blocked_many(world, j, ox[left], oy[left], oh[left])]
                if not len(sub):
                    continue
                cand = lst.get(idx)
                lp = self._cached_local(model, gkey, goal0, True, tier, idx, cand, bool(scr.has_tail[j]))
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
                      cand: Candidate, screened: bool = False) -> LocalPath:
        key = (gkey, tier, idx)
        lp = self._local.get(key)
        if lp is None:
            lp = self._local[key] = self._sample_local(model, goal, leave, cand, self.params.step, screened)
        return lp

    def _accept(self, ctx, lp: LocalPath, cand: Candidate, full_prefilter: bool,
                shared: bool = True) -> Transition | None:
        """The transition of a sampled candidate if it keeps clear of everything, else None."""
        model, origin, dest, o, g, avoid, avoid_idx, exclude = ctx
        if not lp.origin_clear:
            return None
        world = self._world_from(model, origin)
        # quick rejection on every k-th sample (exact poses), then the full test
        if full_prefilter and not world.path_ok(to_world(lp.path[::self.params.coarse_every], o, g)):
            return None
        self.counters["checks"] += 1
        wpath = to_world(lp.path, o, g)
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

    def _sample_local(self, model: RigModel, goal, leave: bool, cand: Candidate, step: float,
                      screened: bool = False) -> LocalPath:
        """A candidate sampled every ``step`` m in the origin's frame, with its reach and origin-pile test
        (``screened``: its quick origin-pile test was passed already)."""
        if leave and not screened and screen.origin_blocked(cand.segments, cand.exempt_segments, model,
                                                            model.pile_radius + self.params.margin, step):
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
                d = screen.origin_pile_distance(rest[:, 1], rest[:, 2], rest[:, 3], model)
                origin_clear = bool(d.min() >= model.pile_radius + self.params.margin - 1e-9)
        return LocalPath(path, reach, origin_clear, Word(model, step, cand.segments, path))
