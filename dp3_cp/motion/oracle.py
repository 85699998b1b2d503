"""The transition oracle: fastest clear motions between holes, start and park poses.

``Oracle(instance)`` implements :class:`~dp3_cp.motion.api.MotionOracle`. A
query (:mod:`.query`, a mixin) plans in the origin's local frame (:class:`~.planner.LocalPlanner`),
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
< ``query`` (one query), ``tables``, ``via`` (staging poses) < ``oracle``.

Durations in seconds, lengths in metres, headings in radians.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from shapely.geometry import Polygon

from ..geometry import disc_obstacles, footprint
from ..instance import Instance, Pose, RigModel
from .api import HOLE, PARK, START, Endpoint, Transition, TransitionTable
from .lazy import LocalPath, with_avoided, wrap as _wrap
from .planner import LocalPlanner, PlannerParams
from .query import Queries
from .tables import TableBuilder
from .via import VIA, ViaMotions
from .world import CollisionWorld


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



class Oracle(Queries, TableBuilder, ViaMotions):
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
        #: per manoeuvre prefix, whether it meets the piles of a query (:meth:`~.query.Queries._prefixes_met`)
        self._met: collections.OrderedDict[tuple, object] = collections.OrderedDict()
        self._memo: dict[tuple, tuple[Transition | None, int, int, bool]] = {}
        self._endpoint_ok: dict[tuple, bool] = {}
        self._dwell: dict[tuple, frozenset[str]] = {}  #: (model name, endpoint) -> holes its footprint touches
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
        """The holes (ids, not the endpoint's own) whose piles the footprint standing on the endpoint touches
        (kept: every query around piles asks it of both its ends)."""
        key = (model.name, endpoint)
        hit = self._dwell.get(key)
        if hit is None:
            p = self.pose(endpoint)
            hit = self._dwell[key] = self.world(model).dwell_touches(p.x, p.y, p.heading, endpoint.ref)
        return hit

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
