"""The common representation of the DP3-solver (Mansouri et al. 2016, section 3): the missions' decisions.

:class:`Representation` holds the total order of the holes (sequencing), their
approach headings with the motions found (motion planning), the rig of each
hole (allocation), an STN of the missions' time points (temporal) and the
orderings posted between overlapping occupancies of different rigs
(coordination). Each sub-problem (one module each: :mod:`.sequencing`,
:mod:`.motion`, :mod:`.allocation`, :mod:`.temporal`, :mod:`.coordination`)
collects its decision variables from it, proposes values through
:mod:`.heuristics`, and validates them with its own solver.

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
import time
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import networkx as nx
from shapely.geometry import Polygon

from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle, Transition
from ..patterns import SequencePattern
from ..stn import STN
from ..topology import RowEndDistances, Rows
from ..runs import Allocation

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
    #: the order is grown from its end (the paper's formulation: the hole without a predecessor is
    #: valued by the hole that precedes it) instead of from its first hole
    backward: bool = False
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
    #: holes that begin a run of their own: the move into them from the hole before them in the order was
    #: not found, so the allocation must cut the order there (at most one fewer than the rigs)
    breaks: set[str] = field(default_factory=set)
    complete_orders: int = 0  #: times the order was complete and allocation was asked for values
    replanned: int = 0  #: motions the plan realisation had to re-plan
    deadline: float = float("inf")  #: time.monotonic() past which long validations give up (Timeout)
    names: itertools.count = field(default_factory=itertools.count)

    @property
    def in_order(self) -> set[str]:
        return set(self.order)

    @property
    def unsequenced(self) -> set[str]:
        """The holes not yet in the order (backward: every one of them is drilled before the order's holes)."""
        return {t.id for t in self.instance.targets} - set(self.order)

    @property
    def growing(self) -> str | None:
        """The hole the order grows from: its last (forward) or its first (backward); None when empty."""
        if not self.order:
            return None
        return self.order[0] if self.backward else self.order[-1]

    def beside(self, hole: str) -> str | None:
        """The hole next to ``hole`` on the side the order was grown from (its predecessor forward, its
        successor backward), or None."""
        i = self.order.index(hole)
        j = i + 1 if self.backward else i - 1
        return self.order[j] if 0 <= j < len(self.order) else None

    def ttc(self) -> float:
        """Earliest TTC (s) of the rigs timed so far: latest park arrival."""
        arr = [self.stn.earliest(p["park_arrive"]) for p in self.points.values() if "park_arrive" in p]
        return max(arr, default=0.0)
