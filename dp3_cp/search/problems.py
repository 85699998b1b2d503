"""The common representation and the five sub-problems of the DP3-solver (Mansouri et al. 2016, section 3).

:class:`Representation` holds the missions' decisions: the total order of the
holes (sequencing), their approach headings with the motions found
(motion planning), the rig of each hole (allocation), an STN of the missions'
time points (temporal) and the orderings posted between overlapping
occupancies of different rigs (coordination). Each sub-problem collects its
decision variables from it, proposes values through :mod:`.heuristics`, and
validates them with its solver: sequencing keeps a total order; motion asks
the motion oracle for a transition avoiding the piles of all preceding holes;
allocation checks that each rig can reach its first hole and its park pose;
temporal and coordination post constraints to the STN (:mod:`dp3_cp.stn`),
which refuses inconsistent ones.

Sequencing is grown forward: the decision variable is the tail of the order
(the hole without a successor) and its value the hole that follows it. This is
the mirror image of the paper's formulation (a hole without a predecessor,
valued by the hole that precedes it): both decide a total order one
precedence at a time, and growing forward lets the motion sub-problem validate
each new hole from a pose that is already decided.

Timing model (seconds). Per drilled hole v: ``S`` (start of the move to it),
``A = S + duration`` (arrival), ``DS = A + level_s`` (drill start), ``DE = DS +
drill`` (drill end: the pile exists from then on), ``E = DE + delevel_s``; the
next move starts at or after ``E`` (a rig waits standing on the hole it
leaves). Motions are driven at the oracle's timing, so the interval of sweep
polygon k of a move is ``[S + a_k, S + b_k]``. A rig stands on its start pose
from 0 until its first move and on its park pose from its arrival on.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping, Sequence

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import Polygon

from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle, Transition
from ..patterns import SequencePattern
from ..stn import ORIGIN, STN, InconsistentError
from ..topology import RowEndDistances, Rows
from .allocation import Allocation, allocations
from .engine import Backjump
from .heuristics import rank_headings, rank_heads, rank_successors

PILE_MARGIN_S = 0.01  #: a motion touching a pile ends at least this long before the pile appears (s)
OVERLAP_TOL_S = 1e-6  #: intervals overlapping by less than this do not conflict (s)


class CountingOracle:
    """Wraps a :class:`MotionOracle` and counts the transition queries (oracle calls)."""

    def __init__(self, oracle: MotionOracle):
        self.inner = oracle
        self.calls = 0
        self.failures = 0
        self.time_s = 0.0
        self.failure_time_s = 0.0
        self.trace: list | None = None  #: set to a list to record (rig, origin, dest, n piles, found, s)

    def transition(self, rig_id: str, origin: Endpoint, dest: Endpoint,
                   piles: frozenset[str] = frozenset()) -> Transition | None:
        self.calls += 1
        t0 = time.perf_counter()
        tr = self.inner.transition(rig_id, origin, dest, piles)
        dt = time.perf_counter() - t0
        self.time_s += dt
        if tr is None:
            self.failures += 1
            self.failure_time_s += dt
        if self.trace is not None:
            self.trace.append((rig_id, origin, dest, len(piles), tr is not None, dt))
        return tr

    def pose(self, endpoint: Endpoint):
        return self.inner.pose(endpoint)

    def footprint(self, endpoint: Endpoint, rig_id: str) -> Polygon:
        return self.inner.footprint(endpoint, rig_id)

    def table(self, rig_id: str):
        return self.inner.table(rig_id)


@dataclass(frozen=True)
class TimeRef:
    """A time: STN point ``p`` plus ``offset`` seconds."""

    p: int
    offset: float = 0.0


@dataclass(frozen=True)
class Occupancy:
    """Space a rig (or a pile) occupies from ``start`` to ``end`` (None: forever)."""

    rig: str
    kind: str  #: "sweep", "dwell", "start", "park" or "pile"
    label: str
    polygon: Polygon | None
    start: TimeRef
    end: TimeRef | None
    touches: frozenset[str] = frozenset()  #: holes whose piles this occupancy would touch


@dataclass
class Representation:
    """The common representation of the search (see the module docstring)."""

    instance: Instance
    oracle: CountingOracle
    rows: Rows
    graph: nx.Graph
    pos: dict[str, tuple[float, float]]
    fence: RowEndDistances
    open_set: frozenset[str]
    patterns: Sequence[SequencePattern]
    reference_rig: str  #: the rig whose model validates motions before allocation
    row_plan: Mapping[str, Sequence[int]] | None = None  #: rig -> rows (0-based) it drills, in order
    order: list[str] = field(default_factory=list)
    heading: dict[str, int] = field(default_factory=dict)
    link: dict[str, Transition] = field(default_factory=dict)  #: hole -> motion from its predecessor
    allocation: Allocation | None = None
    start_tr: dict[str, Transition | None] = field(default_factory=dict)
    park_tr: dict[str, Transition | None] = field(default_factory=dict)
    run_tr: dict[str, list[Transition]] = field(default_factory=dict)  #: rig -> motions into its holes
    stn: STN = field(default_factory=STN)
    points: dict[str, dict] = field(default_factory=dict)  #: rig -> its time points
    occupancies: dict[str, list[Occupancy]] = field(default_factory=dict)
    pairs: list[tuple[Occupancy, Occupancy]] | None = None  #: spatially overlapping pairs (cache)
    base_stn: STN | None = None  #: the STN of the temporal sub-problem alone (before coordination)
    coord_failures: dict[str, int] = field(default_factory=dict)  #: conflict -> dead ends, this allocation
    forced: list[tuple] = field(default_factory=list)  #: posted coordination values that had no alternative
    coordinations: int = 0
    replanned: int = 0  #: motions the plan realisation had to re-plan
    names: itertools.count = field(default_factory=itertools.count)

    @property
    def in_order(self) -> set[str]:
        return set(self.order)

    def ttc(self) -> float:
        """Earliest TTC (s) of the rigs timed so far: latest park arrival."""
        arr = [self.stn.earliest(p["park_arrive"]) for p in self.points.values() if "park_arrive" in p]
        return max(arr, default=0.0)


# --------------------------------------------------------------------------------------------
# Sequencing
# --------------------------------------------------------------------------------------------

class Sequencing:
    """Decision variable: the tail of the order (or the empty order's first place); value: the next hole.

    Values are the unsequenced holes ranked by h_seq^val, restricted to those within ``max_hop``
    times the neighbour distance of the topology (a rig does not tram across the bench between two
    holes of its sequence; pattern and row-switch suggestions are always kept). With
    ``keep_connected``, a value that would split the unsequenced holes into more groups of the
    neighbour graph than before, cutting off holes within ``fence_zone`` m of the geofence along
    their row, is refused: it strands them (typically the last holes of a row at the fence, when
    a row switch jumps past them), where a rig has no room to come back for them across drilled
    ground, and chronological backtracking would only find that out after trying every order of
    the holes sequenced since. (Holes cut off by the open end stay allowed: rigs reach them
    from outside the pattern.)
    """

    name = "sequencing"

    def __init__(self, max_hop: float = 2.0, keep_connected: bool = True, fence_zone: float = 30.0):
        self.max_hop = max_hop
        self.keep_connected = keep_connected
        self.fence_zone = fence_zone  #: m along the row from the geofence (the bundled patterns' window)
        self.stranding = 0  #: values refused because they would strand holes (statistics)

    def variables(self, st: Representation) -> list:
        n = len(st.instance.targets)
        if len(st.order) >= n:
            return []
        if st.order and st.order[-1] not in st.heading:
            return []  # the tail's heading comes first (motion), so the next move starts from a known pose
        return [st.order[-1] if st.order else None]

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    def values(self, st: Representation, var: str | None) -> Iterator[str]:
        left = {t.id for t in st.instance.targets} - st.in_order
        if st.row_plan:
            yield from self._planned(st, var, left)
            return
        if var is None:
            starts = [(r.start.x, r.start.y) for r in st.instance.rigs]
            yield from rank_heads(sorted(left), st.rows, st.open_set, st.pos, starts)
            return
        prev = st.order[-2] if len(st.order) > 1 else None
        reach = self.max_hop * float(st.graph.graph.get("threshold", 0.0) or 0.0)
        parts = nx.number_connected_components(st.graph.subgraph(left)) if self.keep_connected else 0
        for h, why in rank_successors(var, prev, left, st.in_order, st.rows, st.pos, st.patterns, st.fence):
            if not why.startswith("pattern") and reach > 0 and math.dist(st.pos[h], st.pos[var]) > reach:
                continue
            if self.keep_connected and self._strands(st, left - {h}, parts):
                self.stranding += 1
                continue  # h would cut holes by the fence off from the rest
            yield h

    def _strands(self, st: Representation, rest: set[str], parts: int) -> bool:
        """Whether ``rest`` (the unsequenced holes after a value) splits into more groups than
        ``parts`` with a group cut off (not the largest) holding a hole within ``fence_zone`` m
        of the geofence along its row."""
        comps = list(nx.connected_components(st.graph.subgraph(rest)))
        if len(comps) <= parts:
            return False

        def room(x: str) -> float:
            return min(st.fence.to_start[x], st.fence.to_end[x])

        comps.sort(key=lambda c: (len(c), max(room(x) for x in c)))  # the rest: largest, then roomiest
        return any(room(x) <= self.fence_zone for comp in comps[:-1] for x in comp)

    @staticmethod
    def _planned(st: Representation, var: str | None, left: set[str]) -> Iterator[str]:
        """An operator's row plan as the sequencing heuristic: along the current row, then an end
        of the next planned row (the nearest first)."""
        assert st.row_plan is not None
        plan = [(rig, k) for rig in (r.id for r in st.instance.rigs) for k in st.row_plan.get(rig, ())]
        row_of, pos_of = st.rows.row_of(), st.rows.position_of()
        if var is not None:
            k = row_of[var]
            row = st.rows.rows[k]
            i = pos_of[var]
            for j in (i - 1, i + 1):
                if 0 <= j < len(row) and row[j] in left:
                    yield row[j]
            if any(h in left for h in row):
                return
        nxt = next(((rig, k) for rig, k in plan if any(h in left for h in st.rows.rows[k])), None)
        if nxt is None:
            return
        rig, k = nxt
        row = [h for h in st.rows.rows[k] if h in left]
        ref = st.pos[var] if var is not None else (st.instance.rig(rig).start.x, st.instance.rig(rig).start.y)
        for h in sorted({row[0], row[-1]}, key=lambda h: math.dist(st.pos[h], ref)):
            yield h

    def apply(self, st: Representation, var: str | None, value: str) -> Any | None:
        if value in st.in_order:  # solve-seq: the order stays total (no hole twice)
            return None
        st.order.append(value)
        return value

    def undo(self, st: Representation, token: Any) -> None:
        assert st.order and st.order[-1] == token
        st.order.pop()


# --------------------------------------------------------------------------------------------
# Motion planning
# --------------------------------------------------------------------------------------------

class Motion:
    """Decision variable: the last hole of the order while it has no heading; values: grid headings,
    validated by the oracle from the predecessor's pose around the piles of all preceding holes
    (the first hole from the start pose of the rig nearest to it)."""

    name = "motion"

    def variables(self, st: Representation) -> list:
        if st.order and st.order[-1] not in st.heading:
            return [st.order[-1]]
        return []

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    def values(self, st: Representation, var: str) -> Iterator[int]:
        inst = st.instance
        grid = inst.settings.heading_grid_deg()
        allowed = [k for k, h in enumerate(grid) if h in inst.allowed_headings_deg(var)]
        if len(st.order) > 1:
            prev = st.order[-2]
            origin_heading: int | None = st.heading[prev]
            ox, oy = st.pos[prev]
        else:
            rig_id, _ = self.origin(st, var)
            start = st.instance.rig(rig_id).start
            step = 360.0 / len(grid)
            origin_heading = int(round((start.heading_deg - inst.settings.heading_offset_deg) / step)) % len(grid)
            ox, oy = start.x, start.y
        hx, hy = st.pos[var]
        travel = math.atan2(hy - oy, hx - ox)
        yield from rank_headings(var, allowed, st.rows, st.order, st.heading, origin_heading, len(grid), travel,
                                 math.radians(inst.settings.heading_offset_deg))

    def origin(self, st: Representation, hole: str) -> tuple[str, Endpoint]:
        i = st.order.index(hole)
        if i == 0:
            t = st.pos[hole]
            rig = min(st.instance.rigs, key=lambda r: math.dist((r.start.x, r.start.y), t))
            if rig.model != st.instance.rig(st.reference_rig).model:
                rig = st.instance.rig(st.reference_rig)
            return rig.id, Endpoint.start(rig.id)
        prev = st.order[i - 1]
        return st.reference_rig, Endpoint.hole(prev, st.heading[prev])

    def apply(self, st: Representation, var: str, value: int) -> Any | None:
        rig, origin = self.origin(st, var)
        piles = frozenset(st.order[:-1])
        tr = st.oracle.transition(rig, origin, Endpoint.hole(var, value), piles)
        if tr is None:
            return None
        st.heading[var] = value
        st.link[var] = tr
        return var

    def undo(self, st: Representation, token: Any) -> None:
        del st.heading[token]
        del st.link[token]


# --------------------------------------------------------------------------------------------
# Allocation
# --------------------------------------------------------------------------------------------

class AllocationProblem:
    """Decision variable: the totally ordered holes once every one has a heading and no rig;
    values: complete assignments (h_alloc^val, :mod:`.allocation`). Validation: every rig reaches
    its first hole from its start pose and its park pose from its last hole, and rigs of another
    model than the reference re-validate their motions.

    Where the allocation cuts the order, the motion sub-problem validated the headings of a run's
    first and last holes from and to holes another rig drills; so the validation re-decides them
    (and those of the last ``tail_depth`` holes): the sequence's heading first, then the others.
    When that finds no way to the park pose, the run is tried driven in reverse (the rig drives
    out to the run's far end and drills back), every heading re-decided by a depth-first search
    of at most ``reverse_checks_per_hole`` motions per hole: the run then ends where the
    sequence began it, usually next to the open area the rigs start from (the constructive
    serpentine of the CP planner drives its runs the same way). Both are counted in the
    statistics (``run_end_headings``, ``reversed_runs``)."""

    name = "allocation"

    def __init__(self, max_values: int = 60, per_split: int = 6, tail_depth: int = 1, max_checks: int = 2000,
                 reverse_runs: bool = True, reverse_checks_per_hole: int = 12):
        self.max_values = max_values
        self.per_split = per_split
        self.end_changes = 0  #: run-end headings re-chosen by accepted allocations (statistics)
        self.tail_depth = tail_depth
        self.max_checks = max_checks
        self.reverse_runs = reverse_runs
        self.reverse_checks_per_hole = reverse_checks_per_hole
        self.reversed = 0  #: runs accepted in reverse (statistics)

    def variables(self, st: Representation) -> list:
        n = len(st.instance.targets)
        if st.allocation is None and len(st.order) == n and len(st.heading) == n:
            return ["order"]
        return []

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    def values(self, st: Representation, var: Any) -> Iterator[Allocation]:
        inst = st.instance
        rigs = [r.id for r in inst.rigs]
        weights = {t.id: inst.dwell_time(t.id, inst.model_of(rigs[0])) for t in inst.targets}

        def distance(rig: str, first: str, last: str) -> float:
            r = inst.rig(rig)
            return math.dist((r.start.x, r.start.y), st.pos[first]) + math.dist(st.pos[last], (r.park.x, r.park.y))

        if st.row_plan:  # the operator's row plan fixes the allocation
            row_of = st.rows.row_of()
            runs = {r: tuple(h for h in st.order if row_of[h] in set(st.row_plan.get(r, ()))) for r in rigs}
            yield Allocation(runs, 0.0, 0, 0.0)
            return
        gen = allocations(st.order, rigs, weights=weights, open_set=st.open_set, distance=distance,
                          may_drill=inst.may_drill, per_split=self.per_split)
        yield from itertools.islice(gen, self.max_values)

    def apply(self, st: Representation, var: Any, value: Allocation) -> Any | None:
        inst = st.instance
        start_tr: dict[str, Transition | None] = {}
        park_tr: dict[str, Transition | None] = {}
        run_tr: dict[str, list[Transition]] = {}
        ends: dict[str, int] = {}  # holes whose approach heading this allocation re-chose
        reversed_runs: dict[str, tuple[str, ...]] = {}
        for rig in inst.rigs:
            run = value.runs[rig.id]
            if not run:
                if _same_pose(rig.start, rig.park):
                    start_tr[rig.id] = park_tr[rig.id] = None
                    run_tr[rig.id] = []
                    continue
                tr = _first_found(st.oracle, rig.id, Endpoint.start(rig.id), Endpoint.park(rig.id),
                                  [frozenset(st.order), frozenset()])
                if tr is None:
                    return None
                start_tr[rig.id], park_tr[rig.id], run_tr[rig.id] = None, tr, []
                continue
            legs = self._run_legs(st, rig, run)
            if legs is None and self.reverse_runs and not st.row_plan and len(run) > 1:  # a row plan fixes the sense
                legs = self._run_legs(st, rig, run[::-1], reverse=True)
                if legs is not None:
                    reversed_runs[rig.id] = tuple(run[::-1])
            if legs is None:
                return None
            start_tr[rig.id], run_tr[rig.id], park_tr[rig.id], heads = legs
            ends.update({h: k for h, k in heads.items() if k != st.heading[h]})
        saved = {h: st.heading[h] for h in ends}
        st.heading.update(ends)
        if reversed_runs:
            value = Allocation({r: reversed_runs.get(r, run) for r, run in value.runs.items()},
                               value.imbalance, value.closed_ends, value.distance_m)
            self.reversed += len(reversed_runs)
        st.allocation, st.start_tr, st.park_tr, st.run_tr = value, start_tr, park_tr, run_tr
        st.coord_failures = {}
        self.end_changes += len(ends)
        return saved

    def _run_legs(self, st: Representation, rig, run: Sequence[str], reverse: bool = False
                  ) -> tuple[Transition, list[Transition], Transition, dict[str, int]] | None:
        """Start leg, motions into the run's holes, park leg and the headings of the run's two ends.

        The motions into a run's first hole and out of its last one were validated from and to
        holes of the total order that another rig drills (the allocation cuts the order there),
        so the headings of these two holes are re-decided here: the sequence's heading first,
        then the others of the grid by angular distance from it. Other rigs' piles may exist at
        any time: every motion keeps clear of them where the oracle finds a way (the start leg
        may touch them, coordination orders it before those piles); the park leg must keep clear
        of every pile (a rig that can only park across another rig's holes would have to park
        before that rig drills them)."""
        inst = st.instance
        ref_model = inst.rig(st.reference_rig).model
        index = {h: i for i, h in enumerate(st.order)}
        others = frozenset(st.order) - frozenset(run)
        everything = frozenset(st.order)
        first, last = run[0], run[-1]

        def move(a: str, ha: int, b: str, hb: int, j: int) -> Transition | None:
            """The motion from run[j] = a to b (run[j + 1]) with these headings."""
            own = frozenset(run[:j + 1])
            if rig.model == ref_model and index[b] == index[a] + 1 and ha == st.heading[a] \
                    and hb == st.heading[b] and not (st.link[b].touches & others):
                return st.link[b]
            chain = frozenset(st.order[:index[b]]) if not reverse else frozenset()
            return _first_found(st.oracle, rig.id, Endpoint.hole(a, ha), Endpoint.hole(b, hb),
                                [own | others, own | (chain & others)])

        n = len(run)
        free = {0} | set(range(max(1, n - self.tail_depth), n))  # run positions whose heading may change
        if reverse:
            free = set(range(n))
        budget = [self.max_checks if not reverse else self.reverse_checks_per_hole * n]
        dead: set[tuple[int, int | None]] = set()  # (position, heading before it) that lead nowhere

        def dfs(i: int, prev: int | None) -> tuple[list[Transition], Transition, dict[str, int]] | None:
            if (i, prev) in dead:
                return None
            hole = run[i]
            for h in (self._heading_options(st, hole, reverse) if i in free else [st.heading[hole]]):
                if budget[0] <= 0:
                    return None
                budget[0] -= 1
                if i == 0:
                    tr = _first_found(st.oracle, rig.id, Endpoint.start(rig.id), Endpoint.hole(hole, h),
                                      [others, frozenset()])
                else:
                    assert prev is not None
                    tr = move(run[i - 1], prev, hole, h, i - 1)
                if tr is None:
                    continue
                if i == n - 1:
                    park_sets = [everything, frozenset(run)] if h == st.heading[hole] else [everything]
                    trp = _first_found(st.oracle, rig.id, Endpoint.hole(hole, h), Endpoint.park(rig.id), park_sets)
                    if trp is None or trp.touches & others:
                        continue
                    return [tr], trp, {hole: h}
                rest = dfs(i + 1, h)
                if rest is not None:
                    trs, trp, heads = rest
                    return [tr] + trs, trp, ({hole: h} | heads if i in free else heads)
            if budget[0] > 0:
                dead.add((i, prev))
            return None

        found = dfs(0, None)
        if found is None:
            return None
        trs, trp, heads = found
        return trs[0], trs, trp, heads

    @staticmethod
    def _heading_options(st: Representation, hole: str, reverse: bool = False) -> list[int]:
        """The allowed grid headings of ``hole``: the sequence's first (its opposite for a run
        driven in reverse, so the rig still faces the holes it has drilled), then by angular
        distance from it."""
        inst = st.instance
        grid = inst.settings.heading_grid_deg()
        n = len(grid)
        allowed = [k for k, h in enumerate(grid) if h in inst.allowed_headings_deg(hole)]
        cur = (st.heading[hole] + (n // 2 if reverse else 0)) % n
        return sorted(allowed, key=lambda k: (k != cur, min((k - cur) % n, (cur - k) % n), k))

    def undo(self, st: Representation, token: Any) -> None:
        st.heading.update(token)
        st.allocation = None
        st.coord_failures = {}
        st.start_tr, st.park_tr, st.run_tr = {}, {}, {}


def _first_found(oracle: CountingOracle, rig: str, origin: Endpoint, dest: Endpoint,
                 pile_sets: Sequence[frozenset[str]]) -> Transition | None:
    """The motion around the first pile set (most cautious first) for which the oracle finds one."""
    tried: list[frozenset[str]] = []
    for piles in pile_sets:
        if piles in tried:
            continue
        tried.append(piles)
        tr = oracle.transition(rig, origin, dest, piles)
        if tr is not None:
            return tr
    return None


def _same_pose(a, b) -> bool:
    dh = abs((a.heading - b.heading + math.pi) % (2 * math.pi) - math.pi)
    return math.hypot(a.x - b.x, a.y - b.y) <= 0.01 and math.degrees(dh) <= 0.5


# --------------------------------------------------------------------------------------------
# Temporal
# --------------------------------------------------------------------------------------------

class Temporal:
    """Decision variable: a rig whose missions have motions and a rig but no times; value: the STP of
    its missions (order of its intervals, the sequence, minimum durations); solver: the STN."""

    name = "temporal"

    def variables(self, st: Representation) -> list:
        if st.allocation is None:
            return []
        return [r.id for r in st.instance.rigs if r.id not in st.points]

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    def values(self, st: Representation, var: str) -> Iterator[str]:
        yield "stp"

    def apply(self, st: Representation, var: str, value: str) -> Any | None:
        inst, stn = st.instance, st.stn
        rig = inst.rig(var)
        model = inst.models[rig.model]
        run = st.allocation.runs[var]  # type: ignore[union-attr]
        posted: list[int] = []
        pts: dict = {"visits": []}
        occ: list[Occupancy] = []
        tag = next(st.names)

        def point(name: str) -> int:
            return stn.add_point(f"{var}.{name}#{tag}")

        def exact(a: int, b: int, d: float, label: str) -> None:
            posted.append(stn.add_constraint(a, b, d, d, label))

        try:
            prev_free: int | None = None  # when the rig may leave where it stands
            start_occ_start = TimeRef(ORIGIN)
            for i, (h, tr) in enumerate(zip(run, st.run_tr[var])):
                s, a, ds, de, e = (point(f"{h}.{k}") for k in ("S", "A", "DS", "DE", "E"))
                exact(s, a, tr.duration_s, f"{var} move to {h}")
                exact(a, ds, model.level_s, f"{var} level {h}")
                exact(ds, de, inst.drill_time(h, model), f"{var} drill {h}")
                exact(de, e, model.delevel_s, f"{var} delevel {h}")
                if prev_free is not None:
                    posted.append(stn.add_constraint(prev_free, s, 0.0, label=f"{var} leaves before {h}"))
                    occ[-1] = _close(occ[-1], TimeRef(s))
                else:
                    fp = _footprint_of(st, Endpoint.start(var), var)
                    occ.append(Occupancy(var, "start", f"{var} start", fp, start_occ_start, TimeRef(s),
                                         _pile_touches(st, fp, model.pile_radius)))
                occ += _sweeps(var, f"move to {h}", tr, s, a)
                fp = _footprint_of(st, Endpoint.hole(h, st.heading[h]), var)
                occ.append(Occupancy(var, "dwell", f"{var} on {h}", fp, TimeRef(a), None,
                                     _pile_touches(st, fp, model.pile_radius, exclude=h)))
                pts["visits"].append({"hole": h, "S": s, "A": a, "DS": ds, "DE": de, "E": e, "tr": tr})
                prev_free = e
            park = st.park_tr[var]
            if park is not None:
                sp, ap = point("park.S"), point("park.A")
                exact(sp, ap, park.duration_s, f"{var} move to park")
                if prev_free is not None:
                    posted.append(stn.add_constraint(prev_free, sp, 0.0, label=f"{var} leaves for park"))
                    occ[-1] = _close(occ[-1], TimeRef(sp))
                else:
                    fp = _footprint_of(st, Endpoint.start(var), var)
                    occ.append(Occupancy(var, "start", f"{var} start", fp, start_occ_start, TimeRef(sp),
                                         _pile_touches(st, fp, model.pile_radius)))
                occ += _sweeps(var, "move to park", park, sp, ap)
                fp = _footprint_of(st, Endpoint.park(var), var)
                occ.append(Occupancy(var, "park", f"{var} park", fp, TimeRef(ap), None,
                                     _pile_touches(st, fp, model.pile_radius)))
                pts["park_S"], pts["park_arrive"] = sp, ap
            elif not run:
                fp = _footprint_of(st, Endpoint.start(var), var)
                occ.append(Occupancy(var, "start", f"{var} start (stays)", fp, start_occ_start, None,
                                     _pile_touches(st, fp, model.pile_radius)))
            # drill_last: once every rig is timed, the last holes start drilling after all others
            others_done = all(r.id in st.points for r in inst.rigs if r.id != var)
            if others_done and inst.rules.drill_last:
                all_ds = {v["hole"]: v["DS"] for p in list(st.points.values()) + [pts] for v in p["visits"]}
                last = set(inst.rules.drill_last)
                for l in last:
                    for h, p in all_ds.items():
                        if h not in last and l in all_ds:
                            posted.append(stn.add_constraint(p, all_ds[l], 0.0, label=f"{l} drilled last"))
        except InconsistentError:
            for c in reversed(posted):
                stn.remove_constraint(c)
            return None
        st.points[var] = pts
        st.occupancies[var] = occ
        st.pairs = None
        st.base_stn = None
        return (var, posted)

    def undo(self, st: Representation, token: Any) -> None:
        var, posted = token
        for c in reversed(posted):
            st.stn.remove_constraint(c)
        del st.points[var]
        del st.occupancies[var]
        st.pairs = None
        st.base_stn = None


def _close(o: Occupancy, end: TimeRef) -> Occupancy:
    return Occupancy(o.rig, o.kind, o.label, o.polygon, o.start, end, o.touches)


def _sweeps(rig: str, label: str, tr: Transition, s: int, a: int) -> list[Occupancy]:
    """The sweep polygons of a move as occupancies; the first carries the piles the move touches."""
    out = []
    for k, (poly, (t0, t1)) in enumerate(zip(tr.sweeps, np.asarray(tr.sweep_times).reshape(-1, 2))):
        out.append(Occupancy(rig, "sweep", f"{rig} {label} [{k}]", poly, TimeRef(s, float(t0)),
                             TimeRef(s, float(t1))))
    # the move as a whole (start to arrival) for the piles it touches
    out.append(Occupancy(rig, "move", f"{rig} {label}", None, TimeRef(s), TimeRef(a), frozenset(tr.touches)))
    return out


def _footprint_of(st: Representation, endpoint: Endpoint, rig: str) -> Polygon:
    return st.oracle.footprint(endpoint, rig)


def _pile_touches(st: Representation, fp: Polygon, radius: float, exclude: str | None = None) -> frozenset[str]:
    """Holes whose pile disc (``radius`` m) the footprint touches."""
    ids = [t.id for t in st.instance.targets]
    pts = shapely.points(np.array([st.pos[h] for h in ids]))
    d = shapely.distance(fp, pts)
    return frozenset(h for h, dd in zip(ids, d) if dd < radius - 1e-3 and h != exclude)


# --------------------------------------------------------------------------------------------
# Coordination
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Conflict:
    """Two occupancies of different rigs that overlap in space and, at the earliest times, in time;
    or an occupancy that touches a pile (``second`` is then the pile's drill end)."""

    first: Occupancy
    second: Occupancy | None
    pile: str | None
    overlap_s: float  #: when the overlap begins (s)


class Coordination:
    """Decision variables: conflicts (see :class:`Conflict`); values: one before the other
    (a pile can only come after); solver: the STN. Variable order: the most constrained first
    (pile conflicts, then the earliest overlap); value order by temporal flexibility: the
    ordering that leaves the earlier TTC first. A conflict that no ordering can resolve even
    without coordination decisions, or that reaches a dead end ``max_dead_ends`` times under one
    allocation, makes the search jump back past the coordination and temporal decisions."""

    name = "coordination"

    def __init__(self, max_dead_ends: int = 4):
        self.max_dead_ends = max_dead_ends

    def variables(self, st: Representation) -> list:
        inst = st.instance
        if st.allocation is None or any(r.id not in st.points for r in inst.rigs):
            return []
        if st.pairs is None:
            st.pairs = _spatial_pairs(st)
        if st.base_stn is None:
            st.base_stn = st.stn.copy()
        est = st.stn.earliest
        out: list[Conflict] = []

        def t(ref: TimeRef | None) -> float:
            return math.inf if ref is None else est(ref.p) + ref.offset

        for a, b in st.pairs:
            a0, a1, b0, b1 = t(a.start), t(a.end), t(b.start), t(b.end)
            if a0 < b1 - OVERLAP_TOL_S and b0 < a1 - OVERLAP_TOL_S:
                out.append(Conflict(a, b, None, max(a0, b0)))
        drill_end = {v["hole"]: (r, v["DE"]) for r, p in st.points.items() for v in p["visits"]}
        for rig, occs in st.occupancies.items():
            for o in occs:
                for h in o.touches:
                    if h not in drill_end:
                        continue
                    de = est(drill_end[h][1])
                    if t(o.end) > de - PILE_MARGIN_S + OVERLAP_TOL_S:
                        out.append(Conflict(o, None, h, max(t(o.start), de)))
        return out

    def choose(self, st: Representation, variables: list) -> Any:
        # the most constrained first: pile conflicts (one possible ordering), then the earliest overlap
        return min(variables, key=lambda c: (c.pile is None, c.overlap_s, c.first.label))

    def values(self, st: Representation, var: Conflict) -> Iterator[tuple]:
        if var.pile is not None:
            options = [("before-pile", var.first, var.pile)]
        else:
            options = [("before", var.first, var.second), ("before", var.second, var.first)]
            options = [o for o in options if o[1].end is not None]
        scored = []
        for o in options:
            c = _post(st, o)
            if c is None:
                continue
            scored.append((st.ttc(), len(scored), o))
            st.stn.remove_constraint(c)
        if not scored:
            what = _describe(var)
            st.coord_failures[what] = st.coord_failures.get(what, 0) + 1
            if st.base_stn is not None and not _feasible_forced(st, options):
                # no ordering fits even with only the coordination decisions that had no alternative
                # (a move touching a pile before it appears): only an earlier choice of sequence,
                # heading or allocation can remove this conflict
                raise Backjump({"coordination", "temporal"}, f"unresolvable: {what}")
            if st.coord_failures[what] >= self.max_dead_ends:
                # the same conflict keeps failing whatever was decided before it under this
                # allocation: give the allocation up rather than enumerate every ordering before it
                raise Backjump({"coordination", "temporal"}, f"dead end {st.coord_failures[what]} times: {what}")
        for _, _, o in sorted(scored, key=lambda s: (s[0], s[1])):
            yield o

    def apply(self, st: Representation, var: Conflict, value: tuple) -> Any | None:
        c = _post(st, value)
        if c is None:
            return None
        st.coordinations += 1
        forced = var.pile is not None  # a pile conflict has one ordering: whatever else is decided
        if forced:
            st.forced.append(value)
        return c, forced

    def undo(self, st: Representation, token: Any) -> None:
        c, forced = token
        st.stn.remove_constraint(c)
        st.coordinations -= 1
        if forced:
            st.forced.pop()


def _post(st: Representation, value: tuple, stn: STN | None = None) -> int | None:
    """Post an ordering to the STN (default: the search's); its constraint id, or None when inconsistent."""
    stn = st.stn if stn is None else stn
    kind, a, b = value
    try:
        if kind == "before-pile":
            de = next(v["DE"] for p in st.points.values() for v in p["visits"] if v["hole"] == b)
            assert a.end is not None
            return stn.add_constraint(a.end.p, de, a.end.offset + PILE_MARGIN_S, label=f"{a.label} before pile {b}")
        assert a.end is not None
        return stn.add_constraint(a.end.p, b.start.p, a.end.offset - b.start.offset,
                                  label=f"{a.label} before {b.label}")
    except InconsistentError:
        return None


def _feasible_forced(st: Representation, options: Sequence[tuple]) -> bool:
    """Whether some ordering of ``options`` fits the temporal sub-problem's STN with only the forced
    coordination decisions posted (:attr:`Representation.forced`, the pile orderings: they hold
    under this allocation whatever the other coordination decisions are)."""
    assert st.base_stn is not None
    stn = st.base_stn.copy() if st.forced else st.base_stn
    for v in st.forced:
        if _post(st, v, stn) is None:
            return False
    for o in options:
        c = _post(st, o, stn)
        if c is not None:
            stn.remove_constraint(c)
            return True
    return False


def _describe(c: Conflict) -> str:
    if c.pile is not None:
        return f"{c.first.label} touches the pile of {c.pile}"
    return f"{c.first.label} overlaps {c.second.label if c.second else '?'}"


def _spatial_pairs(st: Representation) -> list[tuple[Occupancy, Occupancy]]:
    """Pairs of occupancies of different rigs whose polygons intersect (STRtree query)."""
    occs = [o for os_ in st.occupancies.values() for o in os_ if o.polygon is not None]
    if not occs:
        return []
    tree = shapely.STRtree([o.polygon for o in occs])
    left, right = tree.query([o.polygon for o in occs], predicate="intersects")
    out = []
    for i, j in zip(left.tolist(), right.tolist()):
        if i < j and occs[i].rig != occs[j].rig:
            out.append((occs[i], occs[j]))
    return out
