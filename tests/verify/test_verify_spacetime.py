"""Space-time checks on purpose-built scenes: crossing rigs, rotation between samples,
standing rigs, removed rigs in executed plans, and the capped, stable report."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import shapely

from dp3_cp.geometry import footprint_polygons
from dp3_cp.instance import Instance, Pose, Rig, Target
from dp3_cp.plan import PARK, START, Activity, Move, Plan, RigPlan
from dp3_cp.verify import Violation, verify
from dp3_cp.verify.sampling import nominal_dwell, straight_path
from dp3_cp.verify.violation import Collector

BOX = ((-60.0, -40.0), (60.0, -40.0), (60.0, 50.0), (-60.0, 50.0))


def _dwell(inst: Instance, tid: str, t: float, model) -> list[Activity]:
    return nominal_dwell(tid, t, model, inst.drill_time(tid, model))


def crossing(model, delay: float = 0.0) -> tuple[Instance, Plan]:
    """RA drives north across RB's row while RB drives east: their corners meet ~0.5 m deep for
    about a second around t = 30 s (none when RB starts ``delay`` s later). Sample times interleave."""
    ya0, xb0 = 15.3 - 0.8 * 29.95, -3.5 - 0.8 * 29.7
    a = straight_path(0.0, ya0, math.pi / 2, 40.0, 0.05, model, step=0.25)
    b = straight_path(xb0, 0.0, 0.0, 20.0 - xb0, 0.3 + delay, model, step=0.5)
    inst = Instance("verify-cross", BOX, (Target("T1", 20.0, 0.0, 15.0),),
                    (Rig("RA", model.name, Pose(0.0, ya0, math.pi / 2), Pose(0.0, a[-1, 2], math.pi / 2)),
                     Rig("RB", model.name, Pose(xb0, 0.0, 0.0), Pose(12.0, 0.0, 0.0))),
                    {model.name: model})
    act = _dwell(inst, "T1", b[-1, 0], model)
    out = straight_path(20.0, 0.0, 0.0, -8.0, act[-1].t_end, model)
    rb = RigPlan("RB", (Move(START, "T1", b), *act, Move("T1", PARK, out)))
    ra = RigPlan("RA", (Move(START, PARK, a),))
    return inst, Plan(inst.name, max(out[-1, 0], a[-1, 0]), (ra, rb))


def test_crossing_rigs_overlap_briefly_between_samples(model):
    inst, plan = crossing(model)
    found = verify(inst, plan)
    assert {v.rule for v in found} == {"rig-overlap"}, [str(v) for v in found]
    (v,) = found
    assert v.rig == "RA" and 29.3 < v.time < 30.7
    depth = float(v.message.split("(")[1].split(" m deep")[0])
    assert 0.4 < depth < 0.5
    # the overlap is never present at a sample time of both rigs at once
    ta, tb = plan.rig("RA").legs[0].path[:, 0], plan.rig("RB").legs[0].path[:, 0]
    assert not np.intersect1d(ta, tb).size


def test_crossing_rigs_apart_in_time_are_valid(model):
    inst, plan = crossing(model, delay=2.0)
    assert verify(inst, plan) == []


def test_rotation_between_samples_pokes_out_of_the_geofence(model):
    """Turning 60 deg on the spot between two samples sweeps the rear corners 0.5 m out of the fence
    although both sampled footprints are inside (also a curvature violation, by nature: with legal
    kinematics a footprint cannot reach 0.5 m beyond both sampled footprints of one stretch)."""
    r = math.hypot(model.bit_to_rear, model.width / 2)
    phi = math.pi + math.radians(30.0)  # the middle of the rear corners' swept arc, behind the bit
    n = np.array([math.cos(phi), math.sin(phi)])
    tang = np.array([-n[1], n[0]])
    dist = r - 0.5
    half = shapely.Polygon([dist * n + 200 * tang, dist * n - 200 * tang, dist * n - 200 * tang - 200 * n,
                            dist * n + 200 * tang - 200 * n])
    fence_poly = shapely.box(-40, -40, 40, 40).intersection(half)
    fence = tuple(map(tuple, shapely.get_coordinates(fence_poly.exterior)[:-1]))
    path = np.array([[0.0, 0.0, 0.0, 0.0, 1.0], [10.0, 0.0, 0.0, math.radians(60.0), 1.0]])
    fps = footprint_polygons(path[:, 1], path[:, 2], path[:, 3], model)
    assert shapely.covers(fence_poly, fps).all()
    inst = Instance("verify-rot", fence, (Target("T1", 0.0, 0.0, 15.0),),
                    (Rig("R1", model.name, Pose(0.0, 0.0, 0.0), Pose(0.0, 0.0, math.radians(60.0))),),
                    {model.name: model})
    plan = Plan(inst.name, 10.0, (RigPlan("R1", (Move(START, PARK, path),)),))
    found = verify(inst, plan)
    rules = {v.rule for v in found}
    assert {"geofence", "curvature"} <= rules, [str(v) for v in found]
    g = next(v for v in found if v.rule == "geofence")
    assert 0.0 < g.time < 10.0 and "0.49" in g.message


def test_standing_rigs_overlap(builders):
    """Two rows 5.1 m apart: footprints 5.6 m wide overlap 0.5 m while the rigs stand and drill."""
    bench = builders["make_bench"](builders["ROWS2"], name="verify-close")
    close = tuple(replace(t, y=5.1) if t.id in ("T4", "T5") else t for t in bench.targets)
    rigs = tuple(replace(r, start=replace(r.start, y=5.1), park=replace(r.park, y=5.1)) if r.id == "R2" else r
                 for r in bench.rigs)
    inst = replace(bench, targets=close, rigs=rigs)
    plan = builders["make_plan"](inst, {"R1": ["T1", "T2", "T3"], "R2": ["T4", "T5"]})
    found = verify(inst, plan)
    assert {v.rule for v in found} == {"rig-overlap"}
    assert found[0].time == 0.0 and "0.49" in found[0].message


# ---------------------------------------------------------------------------------------
# removed rigs (executed plans)
# ---------------------------------------------------------------------------------------

def removal(builders, model, *, removed_at: float = 317.5, drill_end: float = 317.5,
            r2_holes=("T1", "T2", "T3")) -> tuple[Instance, Plan]:
    """R1 drives east onto T2 and breaks down while drilling it; R2 backs along the row and
    drills T1, T2, T3 after R1 is gone."""
    bench = builders["make_bench"]({"R2": [("T1", 32.0), ("T2", 16.0), ("T3", 0.0)]}, name="verify-removed")
    r1 = Rig("R1", model.name, Pose(-30.0, 0.0, 0.0), Pose(-34.0, 0.0, 0.0))
    fence = ((-50.0, -8.0), (70.0, -8.0), (70.0, 8.0), (-50.0, 8.0))
    inst = replace(bench, rigs=(r1,) + bench.rigs, geofence=fence)
    go = straight_path(-30.0, 0.0, 0.0, 46.0, 0.0, model)
    t = go[-1, 0]
    legs1 = (Move(START, "T2", go), Activity("level", "T2", t, t + 60.0), Activity("drill", "T2", t + 60.0, drill_end))
    legs2 = tuple(builders["rig_legs"](inst, "R2", list(r2_holes)))
    rigs = (RigPlan("R1", legs1, removed_at), RigPlan("R2", legs2))
    return inst, Plan(inst.name, legs2[-1].t_end, rigs, {"name": "simulated"}, executed=True)


def test_removed_rig_cut_short_drill_redrilled_by_another_rig_is_valid(builders, model):
    inst, plan = removal(builders, model)
    assert verify(inst, plan) == []


def test_removed_rig_cut_short_drill_counts_as_not_drilled(builders, model):
    inst, plan = removal(builders, model, r2_holes=("T1", "T3"))
    found = verify(inst, plan)
    assert [v.rule for v in found] == ["drill-once"], [str(v) for v in found]
    assert "T2" in found[0].message and "cut short" in found[0].message


def test_removed_rig_finished_drill_leaves_a_pile(builders, model):
    """The drill ended before the removal: T2 counts as drilled (twice, with R2) and has a pile."""
    inst, plan = removal(builders, model, removed_at=400.0)
    assert {v.rule for v in verify(inst, plan)} == {"drill-once", "pile"}


def test_legs_after_removal(builders, model):
    inst, plan = removal(builders, model, removed_at=300.0)
    assert "removed" in {v.rule for v in verify(inst, plan)}


def test_removed_rig_footprint_lasts_until_removal(builders, model):
    """R1 still stands on T2 until 900 s, when R2 arrives there: overlap."""
    inst, plan = removal(builders, model, removed_at=900.0, drill_end=900.0)
    assert {v.rule for v in verify(inst, plan)} == {"rig-overlap"}


def test_ttc_ignores_removed_rigs(builders, model):
    inst, plan = removal(builders, model)
    assert verify(inst, replace(plan, ttc_s=900.0))[0].rule == "ttc"


# ---------------------------------------------------------------------------------------
# the report
# ---------------------------------------------------------------------------------------

def test_repeats_are_capped_and_order_is_stable(bench1, plan1):
    legs = list(plan1.rig("R1").legs)
    q = legs[4].path.copy()
    q[:, 0] = q[0, 0] + (q[:, 0] - q[0, 0]) / 1.5
    legs[4] = Move(legs[4].origin, legs[4].dest, q)
    plan = replace(plan1, rigs=(replace(plan1.rigs[0], legs=tuple(legs)),), ttc_s=plan1.ttc_s + 1.0)
    first, again = verify(bench1, plan), verify(bench1, plan)
    assert first == again
    assert [v.rule for v in first] == ["ttc", "speed"]
    speed = first[1]
    assert speed.repeats == len(q) - 2 and speed.leg == 4 and speed.rig == "R1"
    assert str(speed).endswith(f"(and {len(q) - 2} more on this leg)")


def test_violation_str_is_one_line():
    v = Violation("speed", "R1", 4, 12.5, "0.9 m/s in forward (limit 0.8 m/s)", repeats=2)
    assert str(v) == "speed: rig R1 leg 4 t=12.500 s: 0.9 m/s in forward (limit 0.8 m/s) (and 2 more on this leg)"
    assert str(Violation("ttc", None, None, None, "x")) == "ttc: x"


def test_collector_folds_by_rule_rig_leg_and_key():
    c = Collector()
    c.add("pile", "R1", 3, 1.0, "a", key="T1")
    c.add("pile", "R1", 3, 2.0, "b", key="T1", count=4)
    c.add("pile", "R1", 3, 2.0, "c", key="T2")
    out = c.violations()
    assert [(v.message, v.repeats) for v in out] == [("a", 4), ("c", 0)]


def test_removed_rig_cut_short_on_its_way(builders, model):
    """R1 breaks down half-way to T2: its last move ends short of T2 at the removal time."""
    inst, plan = removal(builders, model)
    go = plan.rig("R1").legs[0].path
    half = go[: len(go) // 2]
    r1 = RigPlan("R1", (Move(START, "T2", half),), float(half[-1, 0]))
    cut = replace(plan, rigs=(r1, plan.rig("R2")))
    assert verify(inst, cut) == []
    # not at the removal time: the move must reach T2
    early = replace(cut, rigs=(replace(r1, removed_at_s=float(half[-1, 0]) + 5.0), plan.rig("R2")))
    assert {v.rule for v in verify(inst, early)} == {"continuity"}


def test_executed_plan_gear_change_duration_not_checked(bench1, plan1):
    q = plan1.rig("R1").legs[12].path.copy()
    cusp = int(np.flatnonzero(q[:, 4] > 0)[0])
    q[cusp:, 0] -= 3.0
    legs = plan1.rig("R1").legs[:12] + (Move("T3", PARK, q),)
    plan = replace(plan1, rigs=(replace(plan1.rigs[0], legs=legs),), ttc_s=float(q[-1, 0]))
    assert {v.rule for v in verify(bench1, plan)} == {"gear-change"}
    assert verify(bench1, replace(plan, executed=True)) == []
