"""The machine-allocation sub-problem of the DP3-solver (Mansouri et al. 2016, section 3.3).

The decision variable is the totally ordered holes once each has a heading;
its values are complete assignments of rigs to contiguous runs of the order,
best first by h_alloc^val (:func:`dp3_cp.runs.allocations`, shared with the
CP planner's constructive start). The paper's solve-alloc accepts every
assignment; here the assignment is validated by the motions it adds (each rig
from its start pose to its first hole, along its run, to its park pose), the
cheap part of what coordination would find out later.
"""
from __future__ import annotations

import math
import time
from typing import Any, Iterator, Sequence

from ..motion.api import Endpoint, Transition
from ..runs import MAX_IMBALANCE, Allocation, allocations, contiguous_splits, open_cuts
from .engine import Backjump, Timeout
from .representation import CountingOracle, Representation

__all__ = ["AllocationProblem", "Allocation", "allocations", "contiguous_splits", "open_cuts", "MAX_IMBALANCE"]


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
    statistics (``run_end_headings``, ``reversed_runs``).

    A run's motions depend on the order only (the other runs are every other hole), so they are
    searched for once per order and rig, and a run none of whose two ends has a park leg is not
    proposed (nor searched for). ``max_values`` counts the allocations that needed a new
    search; at most ``cheap_factor`` times as many are proposed in all."""

    name = "allocation"

    def __init__(self, max_values: int = 60, per_split: int = 6, tail_depth: int = 1, max_checks: int = 2000,
                 reverse_runs: bool = True, reverse_checks_per_hole: int = 12, cheap_factor: int = 20):
        self.max_values = max_values
        self.cheap_factor = cheap_factor
        self.fresh = 0  #: runs whose motions were searched for at the current order
        self._legs: dict[tuple[str, tuple[str, ...]], Any] = {}  #: (rig, run) -> its legs (None: none), this order
        self._parkable: dict[tuple[str, str], bool] = {}  #: (rig, hole) -> a park leg from it (this order)
        self.per_split = per_split
        self.end_changes = 0  #: run-end headings re-chosen by accepted allocations (statistics)
        self.tail_depth = tail_depth
        self.max_checks = max_checks
        self.reverse_runs = reverse_runs
        self.reverse_checks_per_hole = reverse_checks_per_hole
        self.reversed = 0  #: runs accepted in reverse (statistics)
        self.refused: dict[str, int] = {}  #: why allocations were refused (for the diagnosis)
        self.proposed = 0  #: allocations proposed at the current dead end

    def _refuse(self, why: str) -> None:
        self.refused[why] = self.refused.get(why, 0) + 1

    def _refuse_run(self, rig: str, run: Sequence[str]) -> None:
        self._refuse(f"{rig} has no start, run and park motions for its run {run[0]}..{run[-1]} ({len(run)} holes)")

    def describe(self, st: Representation, var: Any) -> str:
        """The dead end in words (for the diagnosis)."""
        orphans = [t.id for t in st.instance.targets
                   if not any(st.instance.may_drill(r.id, t.id) for r in st.instance.rigs)]
        if orphans:
            return f"no rig may drill {', '.join(orphans)} (rules.forbid)"
        stuck = sorted({h for (_, h), ok in self._parkable.items() if not ok})
        if self.refused:
            why = max(self.refused.items(), key=lambda kv: kv[1])[0]
            return f"none of {self.proposed} allocations tried has the motions it needs; most often: {why}"
        if stuck:
            return (f"no split of the order ends every run at a hole its rig can leave for its park pose "
                    f"around the piles (none from {', '.join(stuck[:8])}{', ...' if len(stuck) > 8 else ''})")
        if not self.proposed:
            return ("no split of the order into contiguous runs gives every rig only holes it may drill "
                    "(rules.forbid)")
        return f"none of {self.proposed} allocations tried could be coordinated"

    def tried_any(self) -> bool:
        """Whether the current order's allocations were refused, or run ends found with no way out, yet."""
        return bool(self.refused) or not all(self._parkable.values())

    def variables(self, st: Representation) -> list:
        n = len(st.instance.targets)
        if st.allocation is None and len(st.order) == n and len(st.heading) == n:
            return ["order"]
        return []

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    def values(self, st: Representation, var: Any) -> Iterator[Allocation]:
        inst = st.instance
        st.complete_orders += 1
        rigs = [r.id for r in inst.rigs]
        weights = {t.id: inst.dwell_time(t.id, inst.model_of(rigs[0])) for t in inst.targets}

        def distance(rig: str, first: str, last: str) -> float:
            r = inst.rig(rig)
            return math.dist((r.start.x, r.start.y), st.pos[first]) + math.dist(st.pos[last], (r.park.x, r.park.y))

        if any(not any(inst.may_drill(r, t.id) for r in rigs) for t in inst.targets):
            # no order can help: give the whole search up at once (describe names the holes)
            raise Backjump({"sequencing", "motion", "allocation"}, "a hole no rig may drill")
        self.proposed, self.refused, self.fresh, self._legs, self._parkable = 0, {}, 0, {}, {}
        if st.row_plan:  # the operator's row plan fixes the allocation
            row_of = st.rows.row_of()
            runs = {r: tuple(h for h in st.order if row_of[h] in set(st.row_plan.get(r, ()))) for r in rigs}
            yield Allocation(runs, 0.0, 0, 0.0)
            return
        index = {h: i for i, h in enumerate(st.order)}
        gen = allocations(st.order, rigs, weights=weights, open_set=st.open_set, distance=distance,
                          may_drill=inst.may_drill, per_split=self.per_split,
                          required={index[b] for b in st.breaks},
                          may_take=lambda r, run: self._may_park(st, inst.rig(r), run))
        for value in gen:
            if self.fresh >= self.max_values or self.proposed >= self.max_values * self.cheap_factor:
                return
            self.proposed += 1
            yield value

    def apply(self, st: Representation, var: Any, value: Allocation) -> Any | None:
        inst = st.instance
        start_tr: dict[str, Transition | None] = {}
        park_tr: dict[str, Transition | None] = {}
        run_tr: dict[str, list[Transition]] = {}
        ends: dict[str, int] = {}  # holes whose approach heading this allocation re-chose
        reversed_runs: dict[str, tuple[str, ...]] = {}
        for rig in inst.rigs:  # first the runs known (or seen at once) to have no way to a park pose
            run = value.runs[rig.id]
            if run and not self._may_park(st, rig, run):
                return self._refuse_run(rig.id, run)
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
                    self._refuse(f"idle {rig.id} has no motion from its start to its park pose")
                    return None
                start_tr[rig.id], park_tr[rig.id], run_tr[rig.id] = None, tr, []
                continue
            found = self._legs_of(st, rig, run)
            if found is None:
                return self._refuse_run(rig.id, run)
            legs, backwards = found
            if backwards:
                reversed_runs[rig.id] = tuple(run[::-1])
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

    def _reversible(self, st: Representation, run: Sequence[str]) -> bool:
        return self.reverse_runs and not st.row_plan and len(run) > 1  # a row plan fixes the sense

    def _may_park(self, st: Representation, rig, run: tuple[str, ...]) -> bool:
        """Whether the run can end at a park pose at all, driven as sequenced or in reverse: the rig has
        a motion to its park pose around every pile of the order from some heading of the run's last
        hole (of its first, reversed). Necessary for :meth:`_park_leg` (a leg around the run's own piles
        that touches no other hole keeps clear of every pile); asked once per rig and hole for one order,
        so the allocations that end a run where no rig can leave are refused without a search."""
        if time.monotonic() > st.deadline:
            raise Timeout()
        ends = [run[-1]] + ([run[0]] if self._reversible(st, run) else [])
        return any(self._can_park(st, rig, end) for end in ends)

    def _can_park(self, st: Representation, rig, hole: str) -> bool:
        key = (rig.id, hole)
        if key not in self._parkable:
            everything = frozenset(st.order)
            self._parkable[key] = any(
                st.oracle.transition(rig.id, Endpoint.hole(hole, h), Endpoint.park(rig.id), everything) is not None
                for h in self._heading_options(st, hole))
        return self._parkable[key]

    def _legs_of(self, st: Representation, rig, run: tuple[str, ...]
                 ) -> tuple[tuple[Transition, list[Transition], Transition, dict[str, int]], bool] | None:
        """:meth:`_run_legs` of the run as sequenced, else reversed (and whether it is), or None; kept for the
        other allocations of the same order (:meth:`values` starts afresh for each order)."""
        key = (rig.id, run)
        if key not in self._legs:
            self.fresh += 1
            legs = self._run_legs(st, rig, run)
            found = None if legs is None else (legs, False)
            if legs is None and self._reversible(st, run):
                legs = self._run_legs(st, rig, run[::-1], reverse=True)
                found = None if legs is None else (legs, True)
            self._legs[key] = found
        return self._legs[key]

    def _park_leg(self, st: Representation, rig, run: Sequence[str], hole: str, h: int) -> Transition | None:
        """The motion from the run's last ``hole`` at heading ``h`` to the rig's park pose, clear of every
        pile (at the sequence's heading, of the run's own piles without touching another rig's holes)."""
        everything = frozenset(st.order)
        park_sets = [everything, frozenset(run)] if h == st.heading[hole] else [everything]
        trp = _first_found(st.oracle, rig.id, Endpoint.hole(hole, h), Endpoint.park(rig.id), park_sets)
        return None if trp is None or trp.touches & (everything - frozenset(run)) else trp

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

        def move(a: str, ha: int, b: str, hb: int, j: int) -> Transition | None:
            """The motion from run[j] = a to b (run[j + 1]) with these headings."""
            own = frozenset(run[:j + 1])
            if rig.model == ref_model and index[b] == index[a] + 1 and ha == st.heading[a] \
                    and hb == st.heading[b] and b in st.link and not (st.link[b].touches & others):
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
                if time.monotonic() > st.deadline:
                    raise Timeout()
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
                    trp = self._park_leg(st, rig, run, hole, h)
                    if trp is None:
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
