"""The joint re-plan after a breakdown: the orphaned holes and the other rigs' remaining work
planned together by CP-SAT from where the rigs are (a start pose on the hole each is drilling),
spliced into the run; its fallback (the orphans appended after the rigs' own work)."""
from __future__ import annotations

from dp3_cp.execute.contingency import Breakdown
from dp3_cp.execute.replan import Takeover, cp_planner, joint_instance
from dp3_cp.execute.run import RunSettings, simulate
from dp3_cp.plan import Move
from dp3_cp.verify import verify


def _run(inst, plan, mode: str):
    logs: list[str] = []
    res = simulate(inst, plan, RunSettings(seed=3, noise=0.1, contingencies=(Breakdown("A", 300.0),),
                                           replan_mode=mode), planner=cp_planner(time_limit=5.0, log=logs.append))
    return res, logs


def test_a_joint_replan_slots_the_orphans_in_between_the_rigs_own_holes(interleave):
    inst, plan = interleave
    assert verify(inst, plan) == []
    assert plan.rig("B").drilled() == ["B1", "B2", "B3"]
    res, logs = _run(inst, plan, "joint")
    ex = res.executed
    assert verify(inst, ex) == []
    drilled = ex.drill_legs()
    assert set(drilled) == {t.id for t in inst.targets}
    assert drilled["A1"][0] == "B" and drilled["A2"][0] == "B"
    order = ex.rig("B").drilled()
    # B's own B3 comes after the orphans: they are interleaved, not appended after its own work
    assert order.index("B3") > order.index("A1") and order.index("B3") > order.index("A2"), order
    assert any("joint re-plan of A1, A2 with the remaining work of B" in n for n in res.notes), res.notes
    # B took over on the hole it was drilling: its next move backs out of that hole
    leave = next(m for m in ex.rig("B").moves() if m.dest in ("A1", "A2", "B2"))
    assert leave.origin in ("B1", "B2") and leave.path[1, 4] == -1.0
    assert any(line.startswith("warm start: TTC") for line in logs), logs
    # the fallback, the orphans after B's own work, is slower
    app, _ = _run(inst, plan, "append")
    assert verify(inst, app.executed) == []
    assert app.executed.rig("B").drilled()[-2:] in (["A1", "A2"], ["A2", "A1"])
    assert res.final_ttc < app.final_ttc


def test_the_joint_bench_starts_each_rig_on_its_hole_with_the_other_piles_in_place(interleave):
    inst, plan = interleave
    b = plan.rig("B")
    arrive_b2 = next(i for i, leg in enumerate(b.legs) if isinstance(leg, Move) and leg.dest == "B2")
    tk = Takeover.of(inst, plan, "B", arrive_b2)
    assert (tk.hole, tk.pending) == ("B2", ("B3",))
    assert b.legs[tk.keep - 1].kind == "delevel" and b.legs[tk.keep - 1].target == "B2"
    assert Takeover.of(inst, plan, "B", -1).pending == ("B1", "B2", "B3")
    assert Takeover.of(inst, plan, "B", len(b.legs) - 1) is None  # moving to park: nothing left
    sub = joint_instance(inst, ["A2"], [tk])
    assert [t.id for t in sub.targets] == ["A2", "B3"]
    (rig,) = sub.rigs
    assert rig.start_on_hole and (rig.start.x, rig.start.y) == (48.0, 20.0) and rig.park == inst.rig("B").park
    # piles of A1 and B1 are obstacles; B2's pile comes with the rig's start (not an obstacle)
    assert len(sub.obstacles) == len(inst.obstacles) + 2


def test_a_joint_plan_that_does_not_verify_falls_back_to_appending(lanes):
    inst, plan, planner, _ = lanes   # the stand-in planner drives from the park pose only
    res = simulate(inst, plan, RunSettings(seed=3, noise=0.1, contingencies=(Breakdown("A", 300.0),)),
                   planner=planner)
    assert verify(inst, res.executed) == []
    assert any("joint re-plan" in n and "no verified plan" in n for n in res.notes), res.notes
    assert any("re-planned A1, A2 for B after their own work" in n for n in res.notes)
