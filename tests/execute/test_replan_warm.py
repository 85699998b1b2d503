"""The re-planner's warm start (the current plan's order and headings for the orphaned holes),
on a stand-in oracle whose motions are given by a rule: which headings it picks and when it gives up."""
from __future__ import annotations

import math

import numpy as np

from dp3_cp.execute.replan import WarmStart, _rig_schedule
from dp3_cp.instance import Pose
from dp3_cp.motion.api import Endpoint, Transition


class RuleOracle:
    """Motions of 10 s wherever ``ok(origin, dest)`` allows; counts the questions."""

    def __init__(self, instance, ok):
        self.instance, self.ok, self.asked = instance, ok, 0
        self.grid = [math.radians(h) for h in instance.settings.heading_grid_deg()]

    def hole_endpoints(self, hole):
        return [Endpoint.hole(hole, k) for k in range(len(self.grid))]

    def pose(self, e):
        t = self.instance.target(e.ref)
        return Pose(t.x, t.y, self.grid[e.heading])

    def transition(self, rig, a, b, piles=frozenset()):
        self.asked += 1
        if not self.ok(a, b):
            return None
        return Transition(a, b, 10.0, 9.0, 0, np.zeros((2, 5)), (), np.zeros((0, 2)))


def test_the_plan_heading_is_kept_unless_the_rig_could_not_leave_the_hole(lanes):
    inst = lanes[0]
    n = len(inst.settings.heading_grid_deg())
    warm = WarmStart(("A1", "A2"), {"A1": 0.0, "A2": math.pi / 2})
    # A1 can be left only from the opposite heading (index n/2); everything else is free
    oracle = RuleOracle(inst, lambda a, b: not (a.is_hole and a.ref == "A1" and a.heading != n // 2))
    sched = _rig_schedule(inst, oracle, "B", ["A1", "A2"], warm)
    assert [(v.target, v.heading) for v in sched.visits] == [("A1", n // 2), ("A2", n // 4)]
    model = inst.model_of("B")
    dwell = model.level_s + inst.drill_time("A1", model) + model.delevel_s
    assert sched.visits[1].move_start_s == sched.visits[0].level_start_s + dwell == 10.0 + dwell
    assert sched.park_start_s == 2 * (10.0 + dwell) and sched.park_transition is not None


def test_no_schedule_when_the_hole_cannot_be_left_or_the_questions_run_out(lanes):
    inst = lanes[0]
    warm = WarmStart(("A1", "A2"), {})
    never = RuleOracle(inst, lambda a, b: not (a.is_hole and a.ref == "A2"))
    assert _rig_schedule(inst, never, "B", ["A1", "A2"], warm) is None
    n = len(inst.settings.heading_grid_deg())
    # every heading of A1; from the first, every heading of A2 and its way to park; then A1 -> A2 only
    # for the other headings of A1 (the heads of A2 are known dead ends)
    assert never.asked == n + 2 * n
    capped = RuleOracle(inst, lambda a, b: not (a.is_hole and a.ref == "A2"))
    assert _rig_schedule(inst, capped, "B", ["A1", "A2"], warm, budget=5) is None and capped.asked <= 6


def test_a_rigs_own_work_is_searched_once_and_kept(lanes):
    inst = lanes[0]
    n = len(inst.settings.heading_grid_deg())
    warm = WarmStart(("A2",), {"B2": 0.0}, {"B": ("B2",)})
    # B2 is reached at its plan heading (index 0) first; from there A2 cannot be reached, from any other
    # heading of B2 it can: a free search changes B2's heading, a search with B2 kept does not
    ok = lambda a, b: not (a.is_hole and a.ref == "B2" and a.heading == 0 and b.is_hole)  # noqa: E731
    free = _rig_schedule(inst, RuleOracle(inst, ok), "B", ["B2", "A2"], warm)
    assert [v.target for v in free.visits] == ["B2", "A2"] and free.visits[0].heading != 0
    memo: dict = {}
    oracle = RuleOracle(inst, ok)
    assert _rig_schedule(inst, oracle, "B", ["B2", "A2"], warm, fixed=1, memo=memo) is None
    assert memo[("B", ("B2",))][0][0] == 0    # B2 at its plan heading, searched once
    asked = oracle.asked
    # the kept part is not searched again
    kept = _rig_schedule(inst, oracle, "B", ["B2", "A2"], warm, fixed=1, memo=memo)
    assert kept is None and oracle.asked - asked == n   # only the n headings of A2 were asked again
