"""``solve_search``: the DP3-solver of Mansouri et al. 2016 as a baseline planner.

Builds the topology and the common representation, runs the backtracking
search of :mod:`.engine` over the five sub-problems in the order of the
paper's ``h_prob`` (sequencing and motion before allocation before temporal
before coordination; within the first pair, the new tail's heading is decided
before the next hole is chosen), turns the earliest-time solution of the STN
into a plan with the shared :func:`dp3_cp.realise.realise`, and checks it with
:func:`dp3_cp.verify.verify`. The search stops at its first plan (it does not
optimise TTC, as in the paper); it proves no lower bound.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

from ..instance import Instance
from ..motion.api import MotionOracle
from ..patterns import SequencePattern, load_patterns
from ..plan import Plan
from ..realise import RigSchedule, Visit, realise
from ..result import FEASIBLE, NO_PLAN, Result
from ..topology import hole_points, instance_rows, open_holes, row_end_distances
from .engine import SearchStats, Stalled, Timeout, backtrack
from .allocation import AllocationProblem
from .coordination import Coordination
from .motion import Motion
from .representation import CountingOracle, Representation
from .sequencing import Sequencing
from .temporal import Temporal

SOLVER_NAME = "search"
STALL_SHARE = 0.25  #: a phase with a phase after it ends when, for this share of its time, it went no deeper
#: and held no complete order


def solve_search(instance: Instance, time_limit: float = 60.0,
                 patterns: Sequence[SequencePattern] | Iterable[str | Path] | bool | None = True,
                 seed: int = 0, oracle: MotionOracle | None = None,
                 log: Callable[[str], None] | None = None,
                 row_plan: Mapping[str, Sequence[int]] | None = None, direction: str = "both",
                 forward_share: float = 0.5) -> Result:
    """Plan ``instance`` with the heuristic meta-CSP search; a :class:`~dp3_cp.result.Result`.

    ``time_limit``: wall seconds for the search. ``patterns``: True (or None) for the bundled
    sequence patterns, False or ``[]`` for none, a list of :class:`SequencePattern` or of
    pattern files / folders. ``seed`` seeds K-means of the topology. ``oracle``: the motion oracle
    (an Oracle with the single-query defaults is wrapped as :func:`default_oracle` says; default:
    :func:`default_oracle`); ``log`` receives a progress line every few seconds.
    ``row_plan``: an operator's plan, rig id -> the rows (1-based, numbered as
    :func:`dp3_cp.topology.instance_rows` finds them) it drills, in order; it replaces the
    sequencing heuristic (along each row, then the next planned row) and fixes the allocation
    (the paper's ad-hoc heuristic of its start-row experiment).
    ``direction``: how the order is grown: ``"forward"`` (from its first hole, with the sequence
    patterns; without breaks for 60 % of the time limit, then a fresh search with them, see
    :mod:`.motion`), ``"backward"`` (from its last hole, the paper's own formulation, see
    :mod:`.sequencing`), or ``"both"`` (the default): forward as above in ``forward_share`` of the
    time limit, then, without a plan, backward in the time left (each phase a fresh search; the
    oracle's motions are kept; a phase with another after it ends, its time going to the next, once for
    ``STALL_SHARE`` of its time it went no deeper than before and held no complete order: on c42 of the
    corpus the forward phases stall at 241-245 of 292 holes within 7 s; on c37 the forward phase holds
    a complete order for seconds at a time while it searches the coordination, and plans it at 19 s).
    A row plan is always driven forward, without breaks.
    Status FEASIBLE with a verified
    plan, or NO_PLAN (time limit reached, search space exhausted, or a plan that failed the
    verifier; ``diagnosis`` says which).
    """
    t_start = time.monotonic()
    oracle = default_oracle(instance, oracle)
    pats = _patterns(patterns)
    counting = CountingOracle(oracle)
    # (backward, breaks, share of the time limit): forward without breaks first (on the bundled
    # benches a break taken at a local dead end commits the allocation to a cut that fails: bench76
    # no plan in 60 s with breaks, 4 s without), then with them, then backward
    fwd = [(False, False, 0.6), (False, True, 0.4)]
    plans = {"forward": fwd, "backward": [(True, True, 1.0)],
             "both": [(b, k, f * forward_share) for b, k, f in fwd] + [(True, True, 1.0 - forward_share)]}
    if direction not in plans:
        raise ValueError(f"direction: expected one of {sorted(plans)}, got {direction!r}")
    legs = plans[direction] if row_plan is None else [(False, False, 1.0)]  # a row plan is driven forward
    deadline = t_start + time_limit
    diagnosis: list[str] = []
    plan: Plan | None = None
    phases: list[dict] = []
    for i, (backward, breaks, share) in enumerate(legs):
        rest = sum(f for _, _, f in legs[i:])
        left = max(0.0, deadline - time.monotonic())
        phase_deadline = min(deadline, time.monotonic() + (share / rest if rest > 0 else 1.0) * left)
        ph = _Phase(instance, counting, pats, seed, row_plan, backward, breaks, phase_deadline)
        last = i == len(legs) - 1
        ph.run(log, t_start, None if last else STALL_SHARE * (phase_deadline - time.monotonic()))
        if ph.found:
            plan, problems_found = realise_plan(instance, oracle, ph.st, {
                "name": SOLVER_NAME, "status": FEASIBLE, "wall_s": round(time.monotonic() - t_start, 3),
                "patterns": [p.name for p in pats], "direction": ph.direction})
            ph.diagnosis += problems_found
            if problems_found:
                plan = None
        phases.append(ph.summary())
        named = len(legs) > 1
        diagnosis += [f"{ph.direction}: {d}" if named else d for d in ph.diagnosis]
        if plan is not None:
            break
    if not ph.st.rows.structured:
        diagnosis.append(f"no row structure found in the holes ({len(ph.st.rows.rows)} fragments): sequenced by a "
                         f"sweep over the neighbour graph")
    wall = time.monotonic() - t_start
    st, stats = ph.st, ph.stats
    out_stats = stats.as_dict()
    out_stats.update({"oracle_calls": counting.calls, "oracle_failures": counting.failures,
                      "oracle_s": round(counting.time_s, 3), "oracle_failure_s": round(counting.failure_time_s, 3),
                      "coordinations": st.coordinations, "run_end_headings": ph.alloc.end_changes,
                      "reversed_runs": ph.alloc.reversed,
                      "stranding_refused": ph.seq.stranding, "exit_refused": ph.motion.exit_refused,
                      "dead_states": len(ph.motion.dead), "dead_state_hits": ph.motion.dead_hits,
                      "breaks": sorted(st.breaks),
                      "structured_rows": st.rows.structured, "direction": ph.direction, "phases": phases,
                      "replanned_in_realisation": st.replanned, "patterns": [p.name for p in pats],
                      "order": list(st.order)})
    if st.allocation is not None:
        out_stats["runs"] = {r: list(run) for r, run in st.allocation.runs.items()}
    if plan is None:
        return Result(SOLVER_NAME, NO_PLAN, None, None, None, wall, iterations=stats.nodes,
                      diagnosis=diagnosis, stats=out_stats)
    return Result(SOLVER_NAME, FEASIBLE, plan, plan.ttc_s, None, wall, iterations=stats.nodes,
                  time_to_first_s=wall, diagnosis=diagnosis, history=[(wall, plan.ttc_s, None)],
                  stats=out_stats)


class _Phase:
    """One backtracking search over a fresh representation, the order grown forward or backward,
    until ``deadline`` (``time.monotonic()``); the oracle (and its memory of motions) is shared."""

    def __init__(self, instance: Instance, counting: CountingOracle, pats: Sequence[SequencePattern], seed: int,
                 row_plan: Mapping[str, Sequence[int]] | None, backward: bool, breaks: bool, deadline: float):
        self.instance, self.counting, self.deadline = instance, counting, deadline
        self.st = st = build_representation(instance, counting, pats, seed)
        st.backward = backward
        st.deadline = deadline
        if row_plan is not None:
            n_rows = len(st.rows.rows)
            bad = [f"{r}: row {k}" for r, ks in row_plan.items() for k in ks if not 1 <= k <= n_rows]
            unknown = [r for r in row_plan if r not in {rg.id for rg in instance.rigs}]
            planned = sorted(k for ks in row_plan.values() for k in ks)
            if bad or unknown or planned != list(range(1, n_rows + 1)):
                from ..errors import InputError
                raise InputError(f"row_plan: expected every row 1..{n_rows} exactly once over known rigs; "
                                 f"got {dict(row_plan)}" + (f" (unknown rigs {unknown})" if unknown else ""))
            st.row_plan = {r: [k - 1 for k in ks] for r, ks in row_plan.items()}
        self.direction = ("backward" if backward else "forward") + (" with breaks" if breaks and not backward else "")
        self.stats = SearchStats()
        self.alloc, self.seq, self.motion = AllocationProblem(), Sequencing(), Motion(breaks=breaks)
        self.found = False
        self.diagnosis: list[str] = []
        self.t0 = time.monotonic()
        self.wall_s = 0.0

    def run(self, log: Callable[[str], None] | None, t_start: float, stall_s: float | None = None) -> None:
        """Search until a solution, an exhausted space, the deadline or (``stall_s``) ``stall_s`` seconds
        without going deeper than before nor holding a complete order; the outcome in ``found`` and
        ``diagnosis``."""
        st, stats, n = self.st, self.stats, len(self.instance.targets)
        problems = [self.motion, self.seq, self.alloc, Temporal(), Coordination()]

        def progress(s: SearchStats) -> None:
            if log is not None:
                log(f"search {time.monotonic() - t_start:7.1f} s ({self.direction}): {len(st.order)}/{n} "
                    f"sequenced, {len(st.heading)} headings, {'allocated' if st.allocation else 'no allocation'}, "
                    f"{st.coordinations} coordinations; nodes {s.nodes}, backtracks {s.backtracks}, "
                    f"oracle calls {self.counting.calls}")

        try:
            self.found = backtrack(st, problems, self.deadline, stats, progress if log is not None else None,
                                   stall_s=stall_s, advanced=lambda s: len(s.order) == n)
            if not self.found:
                self.diagnosis.append("search space exhausted: no combination of the heuristics' values is feasible")
                self.diagnosis += stats.stuck()
        except Stalled:
            self.diagnosis.append(f"no deeper than {stats.max_depth} decisions nor a complete order for "
                                  f"{stall_s:.3g} s: the phase ended after {time.monotonic() - self.t0:.3g} s "
                                  f"({len(st.order)}/{n} holes sequenced), its time left to the next")
            self.diagnosis += stats.stuck()
        except Timeout:
            self.diagnosis.append(f"time limit of {self.deadline - self.t0:.3g} s reached "
                                  f"({len(st.order)}/{n} holes sequenced, {len(st.heading)} with a heading"
                                  + (f", deciding {stats.current}" if stats.current else "") + ")")
            if stats.current == "allocation" and self.alloc.tried_any():  # what the unfinished one has seen
                self.diagnosis.append(f"allocation so far: {self.alloc.describe(st, 'order')}")
            self.diagnosis += stats.stuck()
        self.wall_s = time.monotonic() - self.t0

    def summary(self) -> dict:
        """The phase in numbers, for ``Result.stats["phases"]``."""
        return {"direction": self.direction, "found": self.found, "wall_s": round(self.wall_s, 3),
                "nodes": self.stats.nodes, "backtracks": self.stats.backtracks,
                "sequenced": len(self.st.order)}


def default_oracle(instance: Instance, given: MotionOracle | None = None) -> MotionOracle:
    """The oracle the search uses: :class:`HoleStepOracle` over ``given`` (default: an
    :class:`~dp3_cp.motion.oracle.Oracle` of the instance) and a quick Oracle for the hole-to-hole
    motions. A given oracle that is not an Oracle with the single-query defaults (a test's stub, a
    HoleStepOracle) is used as it is; an Oracle, as ``dp3 solve`` and ``dp3 bench corpus
    --cache-dir`` pass one with its tables, keeps its tables, start and park motions."""
    from ..motion.oracle import Oracle, OracleParams
    base = OracleParams()
    if given is not None and not (type(given) is Oracle and given.params == base):
        return given
    quick = Oracle(instance, params=OracleParams(max_tier=base.table_max_tier, max_checks=base.table_max_checks))
    return HoleStepOracle(given if given is not None else Oracle(instance), quick)


class HoleStepOracle:
    """Hole-to-hole motions from ``quick``, every other motion (from a start pose, to a park pose)
    and the poses and footprints from ``full``.

    The search asks the oracle one motion at a time and most of its time goes into motions that
    do not exist (a failed query checks every candidate up to the oracle's limits). ``quick``
    has the limits the CP-SAT planner uses for its transition tables (``table_max_tier``,
    ``table_max_checks``): on a jittered 50-hole bench a failed hole-to-hole query costs 0.5 s
    there against 1.6 s with the single-query defaults (2-core machine, load 14), for 4 of 8
    headings found against 6 at a row end by the fence. The long start and park motions need
    the deeper search of ``full``. Both plan motions of one word only, as the paper's planner does
    (:meth:`~dp3_cp.motion.oracle.Oracle.one_word`: no staging poses, :mod:`dp3_cp.motion.via`): with
    them the search took far holes and park legs through detours and spent its time on them (2026-12-24,
    60 s, one after the other with the code before: c06 and c07 lost their plans, c19's TTC went from
    1.9 to 3.1 times the bound).
    """

    def __init__(self, full: MotionOracle, quick: MotionOracle):
        self.full, self.quick = full, quick

    def transition(self, rig_id, origin, dest, piles=frozenset()):
        use = self.quick if origin.is_hole and dest.is_hole else self.full
        return use.one_word(rig_id, origin, dest, piles)

    def pose(self, endpoint):
        return self.full.pose(endpoint)

    def footprint(self, endpoint, rig_id):
        return self.full.footprint(endpoint, rig_id)

    def table(self, rig_id):
        return self.full.table(rig_id)


def _patterns(patterns) -> list[SequencePattern]:
    if patterns is True or patterns is None:
        return load_patterns(None)
    if patterns is False:
        return []
    items = list(patterns)
    if all(isinstance(p, SequencePattern) for p in items):
        return items
    return load_patterns(items)


def build_representation(instance: Instance, oracle: CountingOracle, patterns: Sequence[SequencePattern],
                         seed: int = 0) -> Representation:
    """The empty common representation of ``instance``: topology, fence distances, open holes."""
    graph, rows = instance_rows(instance, seed=seed)
    ids, pts = hole_points(instance)
    fence = instance.geofence_polygon()
    ref = instance.rigs[0].id
    room = instance.model_of(ref).length
    return Representation(
        instance=instance, oracle=oracle, rows=rows, graph=graph,
        pos={h: (float(x), float(y)) for h, (x, y) in zip(ids, pts)},
        fence=row_end_distances(fence, ids, pts, rows.direction),
        open_set=open_holes(graph, fence, room), patterns=list(patterns), reference_rig=ref)


def schedules(st: Representation) -> list[RigSchedule]:
    """Per-rig visits and times from the STN's earliest-time solution."""
    est = st.stn.earliest
    out = []
    for rig in st.instance.rigs:
        pts = st.points[rig.id]
        visits = tuple(Visit(v["hole"], st.heading[v["hole"]], est(v["S"]), est(v["A"]), transition=v["tr"])
                       for v in pts["visits"])
        park_s = est(pts["park_S"]) if "park_S" in pts else 0.0
        out.append(RigSchedule(rig.id, visits, park_s, st.park_tr.get(rig.id)))
    return out


def realise_plan(instance: Instance, oracle: MotionOracle, st: Representation, solver: dict
                 ) -> tuple[Plan, list[str]]:
    """The plan of a solved representation and the problems found: realisation failures or
    violations of :func:`dp3_cp.verify.verify` (empty: a verified plan)."""
    from ..verify import verify
    real = realise(instance, oracle, schedules(st), solver=solver)
    problems = list(real.failures)
    problems += [f"verify: {v}" for v in verify(instance, real.plan)]
    st.replanned = len(real.replanned)
    return real.plan, problems


def search_solver(instance: Instance, *, time_limit: float = 60.0, workers: int = 1, seed: int = 0,
                  log: Callable[[str], None] | None = None, patterns: bool = True,
                  oracle: MotionOracle | None = None, direction: str = "both") -> Result:
    """:func:`solve_search` with the calling convention of ``dp3 solve``'s solver table
    (``workers`` is accepted and ignored: the search is sequential)."""
    del workers
    return solve_search(instance, time_limit=time_limit, patterns=patterns, seed=seed, log=log, oracle=oracle,
                        direction=direction)
