"""solve_search end to end on the bundled tiny benches: every plan goes through the verifier."""
from __future__ import annotations

import pytest

from dp3_cp.instance import load_instance
from dp3_cp.result import FEASIBLE, NO_PLAN
from dp3_cp.search import solve_search
from dp3_cp.verify import verify


@pytest.fixture(scope="module")
def tiny1(instances_dir):
    return load_instance(instances_dir / "tiny1.json")


def test_search_plans_tiny1_and_the_plan_verifies(tiny1):
    res = solve_search(tiny1, time_limit=120, patterns=True, seed=0)
    assert res.status == FEASIBLE, res.diagnosis
    assert res.plan is not None and verify(tiny1, res.plan) == []
    assert res.ttc_s == pytest.approx(res.plan.ttc_s) and res.time_to_first_s is not None
    assert res.plan.solver["name"] == "search"
    st = res.stats
    assert st["oracle_calls"] >= 2 and st["nodes"] >= 4  # sequencing, motion, allocation, temporal
    assert set(st["time_s"]) >= {"sequencing", "motion", "allocation", "temporal"}
    assert st["runs"] == {"R1": ["T001"]}
    assert res.plan.rig("R1").drilled() == ["T001"]


def test_search_time_limit_gives_no_plan(tiny1):
    res = solve_search(tiny1, time_limit=0.0, patterns=False)
    assert res.status == NO_PLAN and res.plan is None
    assert any("time limit" in d for d in res.diagnosis)


@pytest.mark.slow
def test_search_two_rigs_allocation_and_coordination_verify(instances_dir):
    inst = load_instance(instances_dir / "tiny4.json")
    res = solve_search(inst, time_limit=150, patterns=True, seed=0)
    assert res.status == FEASIBLE, res.diagnosis
    assert verify(inst, res.plan) == []
    runs = res.stats["runs"]
    assert sorted(h for run in runs.values() for h in run) == ["T001", "T002", "T003", "T004"]
    assert all(len(run) == 2 for run in runs.values())  # evenly shared, contiguous in the order
    order = res.stats["order"]
    for run in runs.values():
        i = order.index(run[0])
        assert order[i:i + len(run)] == run
    assert res.stats["nodes_by"].get("coordination", 0) >= 1  # the rigs' motions had to be ordered
    for rig in inst.rigs:
        assert res.plan.rig(rig.id).drilled() == runs[rig.id]


def test_row_plan_is_checked(instances_dir):
    from dp3_cp.errors import InputError

    inst = load_instance(instances_dir / "tiny4.json")
    with pytest.raises(InputError, match="row_plan: expected every row 1..2 exactly once"):
        solve_search(inst, time_limit=5, row_plan={"R1": [1]})
    with pytest.raises(InputError, match="unknown rigs"):
        solve_search(inst, time_limit=5, row_plan={"R1": [1], "R9": [2]})


def test_a_stalled_phase_leaves_its_time_to_the_next(tiny1, monkeypatch):
    """The forward phases stall (faked here: the engine raises Stalled at once); each is given a stall
    time, the last phase none, and the backward phase that follows plans tiny1, verified."""
    from dp3_cp.search import solve as search_solve
    from dp3_cp.search.engine import Stalled

    real, seen = search_solve.backtrack, []

    def fake(st, problems, deadline, stats, progress=None, stall_s=None, advanced=None):
        seen.append((st.backward, stall_s))
        assert advanced(st) is False  # nothing sequenced yet: the order is not complete
        if not st.backward:
            raise Stalled()
        return real(st, problems, deadline, stats, progress, stall_s=stall_s, advanced=advanced)
    monkeypatch.setattr(search_solve, "backtrack", fake)
    res = solve_search(tiny1, time_limit=60, patterns=True, seed=0)
    assert res.status == FEASIBLE and verify(tiny1, res.plan) == []
    assert [b for b, _ in seen] == [False, False, True]
    assert all(s is not None and 0 < s <= search_solve.STALL_SHARE * 60 for _, s in seen[:2]) and seen[2][1] is None
    assert res.stats["direction"] == "backward"
    assert sum("its time left to the next" in d for d in res.diagnosis) == 2
