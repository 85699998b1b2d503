"""The verifier on hand-built plans: valid ones pass, one mutation per rule is caught.

Each mutation breaks one rule of docs/RULES.md on a valid plan of the tiny
benches of conftest.py and asserts that the rule's id is reported, and, where
the mutation breaks nothing else by nature, that nothing else is.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely

from dp3_cp.geometry import footprint_polygons
from dp3_cp.instance import Rules, Settings
from dp3_cp.plan import PARK, START, Activity, Move, Plan, RigPlan
from dp3_cp.verify import verify
from dp3_cp.verify.sampling import arc_path, continue_from, hold, join, nominal_dwell, straight_path


def rules_of(instance, plan) -> set[str]:
    return {v.rule for v in verify(instance, plan)}


def set_leg(plan: Plan, rid: str, i: int, leg) -> Plan:
    rigs = tuple(replace(r, legs=r.legs[:i] + (leg,) + r.legs[i + 1:]) if r.id == rid else r for r in plan.rigs)
    return replace(plan, rigs=rigs)


def set_path(plan: Plan, rid: str, i: int, path: np.ndarray) -> Plan:
    mv = plan.rig(rid).legs[i]
    return set_leg(plan, rid, i, Move(mv.origin, mv.dest, path))


def retime_path(plan: Plan, rid: str, i: int, path: np.ndarray) -> Plan:
    """Replace a move's path and shift every later leg of the rig by the change of its end time."""
    r = plan.rig(rid)
    dt = path[-1, 0] - r.legs[i].t_end
    legs = list(r.legs)
    legs[i] = Move(legs[i].origin, legs[i].dest, path)
    for j in range(i + 1, len(legs)):
        leg = legs[j]
        if isinstance(leg, Move):
            q = leg.path.copy()
            q[:, 0] += dt
            legs[j] = Move(leg.origin, leg.dest, q)
        else:
            legs[j] = Activity(leg.kind, leg.target, leg.t_start + dt, leg.t_end + dt)
    return with_ttc(replace(plan, rigs=tuple(replace(x, legs=tuple(legs)) if x.id == rid else x
                                             for x in plan.rigs)))


def with_ttc(plan: Plan) -> Plan:
    """The plan with ttc_s set to the latest park arrival (after a mutation changed times)."""
    ends = [r.moves()[-1].t_end for r in plan.rigs if r.removed_at_s is None and r.moves()]
    return replace(plan, ttc_s=max(ends, default=0.0))


# ---------------------------------------------------------------------------------------
# valid plans
# ---------------------------------------------------------------------------------------

def test_valid_one_rig(bench1, plan1):
    assert verify(bench1, plan1) == []


def test_valid_two_rigs(bench2, plan2):
    assert verify(bench2, plan2) == []


def test_valid_plan_exercises_the_reverse_out_exemption(bench1, plan1, model):
    """Backing out of T1 the footprint covers T1's pile for ~2 m: exempt, so still valid."""
    leave = plan1.rig("R1").legs[4]
    assert leave.origin == "T1"
    p = leave.path[:8]
    polys = footprint_polygons(p[:, 1], p[:, 2], p[:, 3], model)
    d = shapely.distance(polys, shapely.points(np.full(len(p), 32.0), np.zeros(len(p))))
    assert (d < model.pile_radius).all()
    assert "pile" not in rules_of(bench1, plan1)


def test_valid_executed_plan_with_short_durations(bench1, plan1):
    legs = list(plan1.rig("R1").legs)
    d = legs[2]
    legs[2] = Activity("drill", d.target, d.t_start, d.t_end - 100.0)
    legs[1] = Activity("level", "T1", legs[1].t_start, legs[1].t_end - 30.0)
    plan = replace(plan1, rigs=(replace(plan1.rigs[0], legs=tuple(legs)),))
    assert rules_of(bench1, plan) == {"duration"}
    assert verify(bench1, replace(plan, executed=True)) == []


# ---------------------------------------------------------------------------------------
# one mutation per rule
# ---------------------------------------------------------------------------------------

def m_drilled_twice(b, p, bld):
    legs = list(p.rig("R1").legs)
    lv, dr, dl = legs[1:4]
    extra = [Activity("level", "T1", dl.t_end, dl.t_end + 60), Activity("drill", "T1", dl.t_end + 60, dl.t_end + 660),
             Activity("delevel", "T1", dl.t_end + 660, dl.t_end + 705)]
    shift = 705.0
    rest = []
    for leg in legs[4:]:
        if isinstance(leg, Move):
            q = leg.path.copy(); q[:, 0] += shift
            rest.append(Move(leg.origin, leg.dest, q))
        else:
            rest.append(Activity(leg.kind, leg.target, leg.t_start + shift, leg.t_end + shift))
    plan = replace(p, rigs=(replace(p.rigs[0], legs=tuple(legs[:4] + extra + rest)),))
    return b, with_ttc(plan)


def m_never_drilled(b, p, bld):
    return b, with_ttc(bld["make_plan"](b, {"R1": ["T1", "T2"]}))


def m_legs_out_of_order(b, p, bld):
    lv, dr = p.rig("R1").legs[1:3]
    t = lv.t_start
    p = set_leg(p, "R1", 1, Activity("drill", "T1", t, t + (dr.t_end - dr.t_start)))
    return b, set_leg(p, "R1", 2, Activity("level", "T1", t + (dr.t_end - dr.t_start), dr.t_end))


def m_move_from_wrong_hole(b, p, bld):
    mv = p.rig("R1").legs[8]
    return b, set_leg(p, "R1", 8, Move("T1", mv.dest, mv.path))


def m_time_backwards(b, p, bld):
    lv = p.rig("R1").legs[5]
    return b, set_leg(p, "R1", 5, Activity("level", lv.target, lv.t_start - 30.0, lv.t_end))


def m_short_drill(b, p, bld):
    d = p.rig("R1").legs[6]
    return b, set_leg(p, "R1", 6, Activity("drill", d.target, d.t_start, d.t_end - 10.0))


def m_path_jump(b, p, bld):
    q = p.rig("R1").legs[4].path.copy()
    q[:, 2] += 0.3
    return b, set_path(p, "R1", 4, q)


def m_off_grid_heading(b, p, bld):
    return replace(b, settings=Settings(headings=8, heading_offset_deg=10.0)), p


def m_forbidden_heading(b, p, bld):
    return replace(b, rules=Rules(headings={"T2": (180.0,)})), p


def m_sparse_samples(b, p, bld):
    q = straight_path(32.0, 0.0, 0.0, -16.0, p.rig("R1").legs[4].t_start, bld["MODEL"], step=0.6)
    return b, set_path(p, "R1", 4, q)


def m_curvature_spike(b, p, bld):
    q = p.rig("R1").legs[4].path.copy()
    q[10, 3] += math.radians(1.9)
    return b, set_path(p, "R1", 4, q)


def m_sideways_step(b, p, bld):
    q = p.rig("R1").legs[4].path.copy()
    q[10, 2] += 0.01  # 2.3 deg off the heading, chord still within the speed limit
    return b, set_path(p, "R1", 4, q)


def m_too_fast(b, p, bld):
    q = p.rig("R1").legs[4].path.copy()
    q[:, 0] = q[0, 0] + (q[:, 0] - q[0, 0]) / 1.5
    return b, set_path(p, "R1", 4, q)


def m_bad_gear(b, p, bld):
    q = p.rig("R1").legs[4].path.copy()
    q[5, 4] = 0.0
    return b, set_path(p, "R1", 4, q)


def m_gear_change_without_pause(b, p, bld):
    q = p.rig("R1").legs[12].path.copy()
    cusp = int(np.flatnonzero(q[:, 4] > 0)[0])
    q[cusp:, 0] -= 3.0
    return b, with_ttc(set_path(p, "R1", 12, q))


def m_leave_hole_forward(b, p, bld):
    m = bld["MODEL"]
    t0 = p.rig("R1").legs[4].t_start
    q = continue_from(hold(straight_path(32.0, 0.0, 0.0, 2.0, t0, m), m.gear_change_s), -18.0, m)
    return b, retime_path(p, "R1", 4, q)


def m_geofence_notch(b, p, bld):
    # a narrow notch reaching 0.5 m into the footprint band at x = 18.1, swept only while moving T1 -> T2
    fence = ((-45.0, -8.0), (17.9, -8.0), (18.1, -2.3), (18.3, -8.0), (60.0, -8.0), (60.0, 8.0), (-45.0, 8.0))
    return replace(b, geofence=fence), p


def m_obstacle(b, p, bld):
    return replace(b, obstacles=(((22.0, 2.3), (24.0, 2.3), (24.0, 4.0), (22.0, 4.0)),)), p


def m_drive_over_pile(b, p, bld):
    """Drill T2 first, then drive forward over its pile to T1, then back over it to T3."""
    m = bld["MODEL"]
    legs, t = [], 0.0

    def dwell(tid, t):
        return nominal_dwell(tid, t, m, b.drill_time(tid, m))
    q = straight_path(52.0, 0.0, 0.0, -36.0, t, m)
    legs += [Move(START, "T2", q)] + dwell("T2", q[-1, 0])
    q = continue_from(hold(straight_path(16.0, 0.0, 0.0, -3.0, legs[-1].t_end, m), m.gear_change_s), 19.0, m)
    legs += [Move("T2", "T1", q)] + dwell("T1", q[-1, 0])
    q = straight_path(32.0, 0.0, 0.0, -32.0, legs[-1].t_end, m)
    legs += [Move("T1", "T3", q)] + dwell("T3", q[-1, 0])
    q = continue_from(hold(straight_path(0.0, 0.0, 0.0, -8.0, legs[-1].t_end, m), m.gear_change_s), 4.0, m)
    legs += [Move("T3", PARK, q)]
    return b, with_ttc(replace(p, rigs=(RigPlan("R1", tuple(legs)),)))


def _s_curve(x, t0, m, length=1.0, kappa=1 / 9.5):
    """Reverse S-curve from (x, 0, 0 deg): heading returns to 0 with no lateral offset."""
    a = arc_path(x, 0.0, 0.0, -length, kappa, t0, m, step=0.1)
    b = arc_path(a[-1, 1], a[-1, 2], a[-1, 3], -2 * length, -kappa, a[-1, 0], m, step=0.1)
    c = arc_path(b[-1, 1], b[-1, 2], b[-1, 3], -length, kappa, b[-1, 0], m, step=0.1)
    return join(a, b, c)


def m_turn_while_backing_out(b, p, bld):
    m = bld["MODEL"]
    mv = p.rig("R1").legs[4]
    s = _s_curve(32.0, mv.t_start, m)
    assert abs(s[-1, 2]) < 1e-9 and abs(s[-1, 3]) < 1e-12
    q = continue_from(s, -(s[-1, 1] - 16.0), m)
    return b, retime_path(p, "R1", 4, q)


def m_gear_change_while_backing_out(b, p, bld):
    m = bld["MODEL"]
    mv = p.rig("R1").legs[4]
    q = continue_from(hold(straight_path(32.0, 0.0, 0.0, -0.5, mv.t_start, m), m.gear_change_s), 0.25, m)
    q = continue_from(hold(q, m.gear_change_s), -15.75, m)
    return b, retime_path(p, "R1", 4, q)


def m_drill_last(b, p, bld):
    return replace(b, rules=Rules(drill_last=("T1",))), p


def m_forbid(b, p, bld):
    return replace(b, rules=Rules(forbid={"R1": frozenset({"T2"})})), p


def m_wrong_ttc(b, p, bld):
    return b, replace(p, ttc_s=p.ttc_s + 5.0)


def m_wrong_instance(b, p, bld):
    return b, replace(p, instance="another-bench")


def m_unknown_rig(b, p, bld):
    return b, replace(p, rigs=p.rigs + (RigPlan("R9", ()),))


def m_missing_rig(b, p, bld):
    inst = bld["make_bench"](bld["ROWS2"], name=b.name)
    return replace(inst, targets=b.targets), p


def m_no_park_move(b, p, bld):
    return b, replace(p, rigs=(replace(p.rigs[0], legs=p.rigs[0].legs[:-1]),), ttc_s=p.rigs[0].legs[-2].t_end)


MUTATIONS = [
    # (id, mutation, rules that must be reported, exact: nothing else may be)
    ("drill-once-twice", m_drilled_twice, {"drill-once", "leg-order"}, True),
    ("drill-once-never", m_never_drilled, {"drill-once"}, True),
    ("leg-order", m_legs_out_of_order, {"leg-order"}, True),
    ("leg-order-from", m_move_from_wrong_hole, {"leg-order"}, False),
    ("leg-order-no-park", m_no_park_move, {"leg-order"}, True),
    ("time", m_time_backwards, {"time"}, True),
    ("duration", m_short_drill, {"duration"}, True),
    ("continuity", m_path_jump, {"continuity"}, True),
    ("heading-off-grid", m_off_grid_heading, {"heading"}, True),
    ("heading-forbidden", m_forbidden_heading, {"heading"}, True),
    ("spacing", m_sparse_samples, {"spacing"}, True),
    ("gear", m_bad_gear, {"gear"}, False),
    ("curvature", m_curvature_spike, {"curvature"}, True),
    ("sideways", m_sideways_step, {"sideways"}, True),
    ("speed", m_too_fast, {"speed"}, True),
    ("gear-change", m_gear_change_without_pause, {"gear-change"}, True),
    ("reverse-out", m_leave_hole_forward, {"reverse-out", "pile"}, True),
    ("geofence", m_geofence_notch, {"geofence"}, True),
    ("obstacle", m_obstacle, {"obstacle"}, True),
    ("pile-drive-over", m_drive_over_pile, {"pile"}, True),
    ("pile-exemption-ends-turning", m_turn_while_backing_out, {"pile"}, True),
    ("pile-exemption-ends-gear", m_gear_change_while_backing_out, {"pile"}, True),
    ("drill-last", m_drill_last, {"drill-last"}, True),
    ("forbid", m_forbid, {"forbid"}, True),
    ("ttc", m_wrong_ttc, {"ttc"}, True),
    ("instance", m_wrong_instance, {"instance"}, True),
    ("rigs-unknown", m_unknown_rig, {"rigs"}, True),
    ("rigs-missing", m_missing_rig, {"rigs"}, True),
]


@pytest.mark.parametrize("mutate, expected, exact", [pytest.param(f, e, x, id=i) for i, f, e, x in MUTATIONS])
def test_mutation_is_caught(bench1, plan1, builders, model, mutate, expected, exact):
    bld = dict(builders, MODEL=model)
    inst, plan = mutate(bench1, plan1, bld)
    found = verify(inst, plan)
    got = {v.rule for v in found}
    assert expected <= got, [str(v) for v in found]
    if exact:
        assert got == expected, [str(v) for v in found]
    for v in found:
        assert str(v).startswith(v.rule + ":") and "\n" not in str(v)
