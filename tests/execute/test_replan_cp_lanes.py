"""Re-planning after a breakdown with the real CP-SAT planner, the orphans appended after the other
rig's own work (``replan_mode="append"``, the joint re-plan's fallback): motion tables of the
sub-instance, the current plan as warm start, every hole drilled and the executed plan verified."""
from __future__ import annotations

import math

from dp3_cp.execute.contingency import Breakdown
from dp3_cp.execute.replan import cp_planner
from dp3_cp.execute.run import RunSettings, simulate
from dp3_cp.verify import verify


def test_a_breakdown_mid_drill_is_replanned_by_cp_sat_from_the_current_plan(lanes):
    inst, plan, _, _ = lanes
    logs: list[str] = []
    planner = cp_planner(time_limit=5.0, log=logs.append)
    res = simulate(inst, plan, RunSettings(seed=3, noise=0.1, contingencies=(Breakdown("A", 300.0),),
                                           replan_mode="append"), planner=planner)
    ex = res.executed
    assert verify(inst, ex) == []
    drilled = ex.drill_legs()
    assert set(drilled) == {t.id for t in inst.targets}
    # A broke down drilling A1 (cut short, no pile): B drills A1 and A2 after its own holes
    assert ex.rig("A").removed_at_s == 300.0
    assert drilled["A1"][0] == "B" and drilled["A2"][0] == "B"
    assert drilled["A1"][1].t_start > drilled["B2"][1].t_end
    # the warm start (the current plan's order and headings, driven by B) was realised and verified
    warm = [line for line in logs if line.startswith("warm start:")]
    assert warm and "TTC" in warm[0], logs
    for hole in ("A1", "A2"):
        arrive = next(m for m in ex.rig("B").moves() if m.dest == hole)
        assert math.isclose(math.cos(arrive.path[-1, 3]), 1.0, abs_tol=1e-6)  # A's heading, 0 deg
    assert any("re-planned A1, A2 for B" in n for n in res.notes)
