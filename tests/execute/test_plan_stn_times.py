"""Plan -> STN: the earliest-time solution reproduces the plan's times; waits show as slack."""
from __future__ import annotations

import numpy as np
import pytest

from dp3_cp.execute.plan_stn import build_plan_stn, nominal_path
from dp3_cp.verify import verify
from dp3_cp.verify.sampling import continue_from, hold, straight_path


def test_row_plan_earliest_times_are_the_plan_times(row):
    inst, plan = row
    assert verify(inst, plan) == []
    ps = build_plan_stn(inst, plan)
    tl = ps.rigs["R1"]
    kinds = [iv.kind for iv in tl.intervals]
    assert kinds[0] == "start" and kinds[-1] == "park"
    assert kinds.count("drill") == 3 and kinds.count("move") > 4  # moves are cut into several pieces
    np.testing.assert_allclose(ps.earliest_times("R1"), ps.plan_times("R1"), atol=1e-6)
    assert ps.ttc() == pytest.approx(plan.ttc_s, abs=1e-6)
    # every leg's start and end is a point of the chain
    times = set(np.round(ps.plan_times("R1"), 6))
    for leg in plan.rigs[0].legs:
        assert round(leg.t_start, 6) in times


def test_nominal_path_drops_waits_and_keeps_gear_changes(row):
    inst, _ = row
    m = inst.models["pitviper-311"]
    p = straight_path(0.0, 0.0, 0.0, -3.0, 0.0, m)
    p = hold(p, 7.0)                       # a wait (no gear change): dropped
    p = continue_from(p, -2.0, m)
    p = hold(p, 12.0)                      # a gear change held 12 s: kept as gear_change_s
    p = continue_from(p, 2.0, m)
    nom, src = nominal_path(p, m)
    drive = 5.0 / m.reverse_speed + 2.0 / m.max_speed
    assert nom[-1, 0] == pytest.approx(drive + m.gear_change_s)
    assert p[-1, 0] == pytest.approx(drive + 7.0 + 12.0)
    assert src[-1] == len(p) - 1 and np.all(np.diff(src) >= 0)


def test_crossing_wait_is_slack_and_the_tight_plan_is_reproduced(crossing):
    inst, make = crossing
    late = make()                       # B waits at its start until A has parked
    assert verify(inst, late) == []
    ps = build_plan_stn(inst, late)
    assert any(a == "A" and b == "B" for a, _, b, _, _ in ps.precedences)
    np.testing.assert_allclose(ps.earliest_times("A"), ps.plan_times("A"), atol=1e-6)
    slack = ps.plan_times("B")[1:] - ps.earliest_times("B")[1:]
    assert slack.min() > 1.0 and np.ptp(slack) < 1e-6   # the unneeded part of the wait, the same everywhere
    b_start = late.rig("B").legs[0].t_start - slack[0]
    tight = make(b_start)
    assert verify(inst, tight) == []   # the precedences let B go exactly when they allow
    ps2 = build_plan_stn(inst, tight)
    for rig in ("A", "B"):
        np.testing.assert_allclose(ps2.earliest_times(rig), ps2.plan_times(rig), atol=1e-6)
    assert ps2.ttc() == pytest.approx(tight.ttc_s, abs=1e-6)


def test_an_earlier_start_of_b_breaks_the_plan_the_stn_protects(crossing):
    inst, make = crossing
    ps = build_plan_stn(inst, make())
    tl = ps.rigs["B"]
    e = ps.stn.earliest(tl.points[1])
    # starting B well before the STN allows puts it in A's way
    assert any(v.rule == "rig-overlap" for v in verify(inst, make(e - 60.0)))


def test_plan_times_satisfy_every_precedence(crossing):
    inst, make = crossing
    ps = build_plan_stn(inst, make())
    for ra, i, rb, j, _ in ps.precedences:
        assert ps.plan_times(ra)[i] <= ps.plan_times(rb)[j] + 1e-6
    assert ps.stats["precedences"] <= ps.stats["precedences_raw"]


def test_a_motion_near_a_hole_ends_before_its_pile_appears(crossing_near):
    inst, plan = crossing_near   # B's hole lies 0.7 m from the band A sweeps on its way to park
    assert verify(inst, plan) == []
    ps = build_plan_stn(inst, plan)
    assert ps.stats["pile_precedences"] > 0
    b = ps.rigs["B"]
    drill = next(iv for iv in b.intervals if iv.kind == "drill")
    a_park_move = [iv for iv in ps.rigs["A"].intervals if iv.kind == "move" and iv.target == "park"]
    near = [iv for iv in a_park_move if iv.polygon.distance(__import__("shapely").Point(8.0, -3.5)) < 1.0]
    assert near
    # the STN will not let B1's drilling end before A's last motion near it is over
    assert ps.stn.earliest(b.points[drill.index + 1]) >= ps.stn.earliest(ps.rigs["A"].points[near[-1].index + 1])
