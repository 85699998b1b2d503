"""Allocation validation re-decides the headings at a run's ends, and drives a run in reverse when
only that lets its rig reach its park pose (a scripted motion oracle: which legs exist is set by
the test, so the outcome is known)."""
from __future__ import annotations

import numpy as np

from dp3_cp.generate import GeneratorParams, Margins, generate
from dp3_cp.motion.api import Endpoint, Transition
from dp3_cp.search.allocation import Allocation
from dp3_cp.search.allocation import AllocationProblem
from dp3_cp.search.representation import CountingOracle
from dp3_cp.search.solve import build_representation


class ScriptedOracle:
    """Every start leg and hole-to-hole motion exists; a park leg only from the given (hole, heading)."""

    def __init__(self, park_from: set[tuple[str, int]]):
        self.park_from = park_from
        self.asked: list[tuple[Endpoint, Endpoint]] = []

    def transition(self, rig_id, origin, dest, piles=frozenset()):
        self.asked.append((origin, dest))
        if dest.kind == "park" and (origin.ref, origin.heading) not in self.park_from:
            return None
        return Transition(origin, dest, 10.0, 5.0, 0, np.zeros((2, 5)), (), np.zeros((0, 2)))


def _state(park_from):
    inst = generate(GeneratorParams(name="line4", holes_per_row=(4,), rigs=1, margins=Margins(30, 40, 30, 30)))
    st = build_representation(inst, CountingOracle(ScriptedOracle(park_from)), [])
    st.order = [t.id for t in inst.targets]
    st.heading = {h: 0 for h in st.order}
    st.link = {b: st.oracle.transition("R1", Endpoint.hole(a, 0), Endpoint.hole(b, 0))
               for a, b in zip(st.order, st.order[1:])}
    return st


def test_last_hole_heading_rechosen_for_the_park_leg_and_restored_on_undo():
    st = _state({("T004", 1)})
    prob = AllocationProblem()
    value = Allocation({"R1": tuple(st.order)}, 0.0, 0, 0.0)
    token = prob.apply(st, "order", value)
    assert token is not None
    assert st.heading == {"T001": 0, "T002": 0, "T003": 0, "T004": 1}
    assert st.allocation.runs["R1"] == ("T001", "T002", "T003", "T004")
    assert st.park_tr["R1"].origin == Endpoint.hole("T004", 1)
    assert [tr.dest for tr in st.run_tr["R1"]][-1] == Endpoint.hole("T004", 1)
    prob.undo(st, token)
    assert st.heading["T004"] == 0 and st.allocation is None


def test_run_driven_in_reverse_when_only_its_first_hole_reaches_the_park():
    st = _state({("T001", 4)})  # 4: the opposite of the sequence's heading 0
    prob = AllocationProblem()
    token = prob.apply(st, "order", Allocation({"R1": tuple(st.order)}, 0.0, 0, 0.0))
    assert token is not None and prob.reversed == 1
    assert st.allocation.runs["R1"] == ("T004", "T003", "T002", "T001")
    assert [tr.dest.ref for tr in st.run_tr["R1"]] == ["T004", "T003", "T002", "T001"]
    assert st.park_tr["R1"].origin == Endpoint.hole("T001", 4)
    assert all(st.heading[h] == 4 for h in st.order)  # facing the holes drilled before, as forward
    prob.undo(st, token)
    assert all(st.heading[h] == 0 for h in st.order)


def test_no_park_leg_at_all_rejects_the_allocation_and_leaves_the_state():
    st = _state(set())
    prob = AllocationProblem()
    before = dict(st.heading)
    assert prob.apply(st, "order", Allocation({"R1": tuple(st.order)}, 0.0, 0, 0.0)) is None
    assert st.heading == before and st.allocation is None
    prob_fwd = AllocationProblem(reverse_runs=False)
    assert prob_fwd.apply(_state({("T001", 4)}), "order", Allocation({"R1": ("T001", "T002", "T003", "T004")},
                                                                     0.0, 0, 0.0)) is None


def test_a_run_with_no_park_leg_at_either_end_is_refused_before_its_motions_are_searched():
    st = _state({("T002", 0)})  # a park leg only from an inner hole of the run
    prob = AllocationProblem()
    searched = []
    prob._run_legs = lambda *a, **k: searched.append(a)
    assert prob.apply(st, "order", Allocation({"R1": tuple(st.order)}, 0.0, 0, 0.0)) is None
    assert searched == []
    asked = {o.ref for o, d in st.oracle.inner.asked if d.kind == "park"}
    assert asked == {"T001", "T004"}  # the run's two ends, each at every heading
    assert prob.refused and "T001..T004" in next(iter(prob.refused))


def test_a_run_is_searched_once_per_order_and_rig():
    st = _state({("T004", 1)})
    prob = AllocationProblem()
    calls = []
    real = prob._run_legs
    prob._run_legs = lambda *a, **k: calls.append(a[2]) or real(*a, **k)
    value = next(prob.values(st, "order"))  # a new order: nothing known
    token = prob.apply(st, "order", value)
    first = (st.start_tr["R1"], list(st.run_tr["R1"]), st.park_tr["R1"])
    prob.undo(st, token)
    token = prob.apply(st, "order", value)  # e.g. after coordination refused it: the same legs, no search
    assert token is not None and len(calls) == 1
    assert (st.start_tr["R1"], list(st.run_tr["R1"]), st.park_tr["R1"]) == first
    prob.undo(st, token)
    next(prob.values(st, "order"))  # the order reached again (it may have changed): searched again
    assert prob.apply(st, "order", value) is not None and len(calls) == 2


def test_the_diagnosis_names_the_run_ends_no_rig_can_leave():
    st = _state({("T002", 0)})
    prob = AllocationProblem()
    assert list(prob.values(st, "order")) == []  # the only split ends at T004 (or, reversed, T001): no way out
    assert prob.tried_any()
    assert prob.describe(st, "order") == ("no split of the order ends every run at a hole its rig can leave for its "
                                          "park pose around the piles (none from T001, T004)")
    ok = _state({("T004", 0)})
    prob = AllocationProblem()
    assert len(list(prob.values(ok, "order"))) == 1 and not prob.tried_any()
