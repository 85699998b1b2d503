"""Tiny benches built in code with straight-line plans, for the execution tests.

``row``: one rig (R1, heading 0 deg) backs from its start into three holes of a
row, hole to hole, and out to park with a gear change (a reverse, a stop, a
short forward drive).

``crossing``: rig A does the same along the row y = 0 (two holes); rig B
(heading 270 deg) starts just north of that row, drives south across it to
its hole B1 and backs 4 m out to park. B's first move crosses the area A
sweeps on its way from its second hole to park, so B must wait for A: the plan
lets B start at ``b_start`` s (by default after A has parked).

Rig model: models/pitviper-311.json. Paths come from dp3_cp.verify.sampling.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import pytest

from dp3_cp.instance import Instance, Pose, Rig, Target, load_rig_model
from dp3_cp.plan import PARK, START, Activity, Move, Plan, RigPlan
from dp3_cp.verify.sampling import continue_from, hold, nominal_dwell, straight_path

ROOT = Path(__file__).resolve().parents[2]
MODEL = load_rig_model(ROOT / "models" / "pitviper-311.json")


def _activities(instance: Instance, tid: str, t: float) -> list[Activity]:
    return nominal_dwell(tid, t, MODEL, instance.drill_time(tid, MODEL))


def _row_legs(instance: Instance, rid: str, holes: list[str], t0: float = 0.0) -> list:
    rig = instance.rig(rid)
    legs: list = []
    x, y, t, here = rig.start.x, rig.start.y, t0, START
    for tid in holes:
        tg = instance.target(tid)
        path = straight_path(x, y, 0.0, tg.x - x, t, MODEL)
        legs.append(Move(here, tid, path))
        legs += _activities(instance, tid, path[-1, 0])
        t = legs[-1].t_end
        x, here = tg.x, tid
    back = straight_path(x, y, 0.0, rig.park.x - 4.0 - x, t, MODEL)
    path = continue_from(hold(back, MODEL.gear_change_s), 4.0, MODEL)
    legs.append(Move(here, PARK, path))
    return legs


def make_plan(instance: Instance, rigs: dict[str, list]) -> Plan:
    rps = tuple(RigPlan(rid, tuple(legs)) for rid, legs in rigs.items())
    ttc = max((rp.legs[-1].t_end for rp in rps if rp.legs), default=0.0)
    return Plan(instance.name, ttc, rps, {"name": "hand-built"})


@pytest.fixture
def row():
    """(instance, plan): one rig, three holes in a row, no waits."""
    targets = (Target("H1", 32.0, 0.0, 15.0), Target("H2", 16.0, 0.0, 15.0), Target("H3", 0.0, 0.0, 15.0))
    rig = Rig("R1", MODEL.name, Pose(52.0, 0.0, 0.0), Pose(-8.0, 0.0, 0.0))
    inst = Instance(name="exec-row", geofence=((-30.0, -10.0), (70.0, -10.0), (70.0, 10.0), (-30.0, 10.0)),
                    targets=targets, rigs=(rig,), models={MODEL.name: MODEL})
    return inst, make_plan(inst, {"R1": _row_legs(inst, "R1", ["H1", "H2", "H3"])})


def crossing_instance(b_y: float = -20.0) -> Instance:
    """The crossing bench; ``b_y``: the y of B's hole (B parks 4 m north of it)."""
    targets = (Target("A1", 32.0, 0.0, 15.0), Target("A2", 16.0, 0.0, 15.0), Target("B1", 8.0, b_y, 15.0))
    rigs = (Rig("A", MODEL.name, Pose(52.0, 0.0, 0.0), Pose(-8.0, 0.0, 0.0)),
            Rig("B", MODEL.name, Pose(8.0, 4.5, math.radians(270.0)), Pose(8.0, b_y + 4.0, math.radians(270.0))))
    return Instance(name="exec-crossing",
                    geofence=((-30.0, -26.0), (70.0, -26.0), (70.0, 22.0), (-30.0, 22.0)),
                    targets=targets, rigs=rigs, models={MODEL.name: MODEL})


def crossing_plan(instance: Instance, b_start: float | None = None) -> Plan:
    a_legs = _row_legs(instance, "A", ["A1", "A2"])
    if b_start is None:
        b_start = a_legs[-1].t_end + 1.0
    h = math.radians(270.0)
    b = instance.rig("B")
    b1 = instance.target("B1")
    go = straight_path(b.start.x, b.start.y, h, b.start.y - b1.y, b_start, MODEL)
    b_legs: list = [Move(START, "B1", go)]
    b_legs += _activities(instance, "B1", go[-1, 0])
    back = straight_path(b1.x, b1.y, h, -4.0, b_legs[-1].t_end, MODEL)
    b_legs.append(Move("B1", PARK, back))
    return make_plan(instance, {"A": a_legs, "B": b_legs})


@pytest.fixture
def crossing_near():
    """(instance, plan): the crossing bench with B's hole at y = -3.5 m, next to A's path to park."""
    inst = crossing_instance(-3.5)
    return inst, crossing_plan(inst)


@pytest.fixture
def crossing():
    """(instance, plan builder ``b_start -> Plan``)."""
    inst = crossing_instance()
    return inst, lambda b_start=None: crossing_plan(inst, b_start)


# ---------------------------------------------------------------------------------------
# Two lanes, for breakdowns: A on the row y = 0, B on the row y = 20 (both heading 0 deg).
# B parks far west of its row; from there an S-curve (two 90-degree arcs of radius 10 m)
# takes it down onto A's row, so B can drill A's holes after a breakdown of A.
# ---------------------------------------------------------------------------------------

LANE_R = 10.0


def lanes_instance() -> Instance:
    targets = (Target("A1", 32.0, 0.0, 15.0), Target("A2", 16.0, 0.0, 15.0),
               Target("B1", 64.0, 20.0, 15.0), Target("B2", 48.0, 20.0, 15.0))
    rigs = (Rig("A", MODEL.name, Pose(52.0, 0.0, 0.0), Pose(-8.0, 0.0, 0.0)),
            Rig("B", MODEL.name, Pose(84.0, 20.0, 0.0), Pose(-30.0, 20.0, 0.0)))
    return Instance(name="exec-lanes", geofence=((-50.0, -10.0), (100.0, -10.0), (100.0, 30.0), (-50.0, 30.0)),
                    targets=targets, rigs=rigs, models={MODEL.name: MODEL})


def lanes_plan(instance: Instance) -> Plan:
    return make_plan(instance, {"A": _row_legs(instance, "A", ["A1", "A2"]),
                                "B": _row_legs(instance, "B", ["B1", "B2"])})


def lanes_planner(sub: Instance, warm=None) -> Plan | None:
    """A planner for the lanes bench only: B drives from its park down onto row y = 0 and drills the
    given holes of that row from east to west, then backs up the S-curve to park."""
    from dp3_cp.verify.sampling import arc_path, join
    if "B" not in {r.id for r in sub.rigs}:
        return None
    rig = sub.rig("B")
    p = rig.start
    holes = sorted(sub.targets, key=lambda t: -t.x)
    quarter = LANE_R * math.pi / 2
    s1 = arc_path(p.x, p.y, p.heading, quarter, -1 / LANE_R, 0.0, MODEL)
    s2 = arc_path(s1[-1, 1], s1[-1, 2], s1[-1, 3], quarter, 1 / LANE_R, s1[-1, 0], MODEL)
    down = join(s1, s2)
    x0 = down[-1, 1]
    legs: list = [Move(START, holes[0].id, continue_from(down, holes[0].x - x0, MODEL))]
    here = holes[0]
    legs += _activities(sub, here.id, legs[-1].t_end)
    for tg in holes[1:]:
        path = straight_path(here.x, 0.0, 0.0, tg.x - here.x, legs[-1].t_end, MODEL)
        legs.append(Move(here.id, tg.id, path))
        legs += _activities(sub, tg.id, path[-1, 0])
        here = tg
    back = straight_path(here.x, 0.0, 0.0, x0 - here.x, legs[-1].t_end, MODEL)
    r2 = arc_path(back[-1, 1], back[-1, 2], back[-1, 3], -quarter, 1 / LANE_R, back[-1, 0], MODEL)
    r1 = arc_path(r2[-1, 1], r2[-1, 2], r2[-1, 3], -quarter, -1 / LANE_R, r2[-1, 0], MODEL)
    legs.append(Move(here.id, PARK, join(back, r2, r1)))
    others = {r.id: [] for r in sub.rigs if r.id != "B"}   # start = park: nothing to do
    return make_plan(sub, {rig.id: legs, **others})


def row_park_path(instance: Instance):
    """A ParkPath for rigs heading 0 deg on a row: back straight to 4 m past park, stop, 4 m forward."""
    def park_path(rig: str, hole: str, heading: float, piles) -> np.ndarray:
        tg, park = instance.target(hole), instance.rig(rig).park
        back = straight_path(tg.x, tg.y, 0.0, park.x - 4.0 - tg.x, 0.0, MODEL)
        return continue_from(hold(back, MODEL.gear_change_s), 4.0, MODEL)
    return park_path


@pytest.fixture
def lanes():
    """(instance, plan, planner, park_path) of the lanes bench."""
    inst = lanes_instance()
    return inst, lanes_plan(inst), lanes_planner, row_park_path(inst)


# ---------------------------------------------------------------------------------------
# Two rows for a joint re-plan: A backs along y = 0 into A1, A2 and on west to park; B drills
# B1, B2 on the row y = 20, then comes down to the row y = 0 for B3, west of A's holes. When A
# breaks down, A1 and A2 lie on B's way from B2 to B3: a joint re-plan slots them in between.
# ---------------------------------------------------------------------------------------

def interleave_instance() -> Instance:
    from dp3_cp.instance import Settings
    targets = (Target("A1", 32.0, 0.0, 15.0), Target("A2", 16.0, 0.0, 15.0),
               Target("B1", 64.0, 20.0, 15.0), Target("B2", 48.0, 20.0, 15.0), Target("B3", -16.0, 0.0, 15.0))
    rigs = (Rig("A", MODEL.name, Pose(52.0, 0.0, 0.0), Pose(-50.0, 0.0, 0.0)),
            Rig("B", MODEL.name, Pose(84.0, 20.0, 0.0), Pose(-30.0, 20.0, 0.0)))
    return Instance(name="exec-interleave",
                    geofence=((-70.0, -12.0), (100.0, -12.0), (100.0, 32.0), (-70.0, 32.0)),
                    targets=targets, rigs=rigs, models={MODEL.name: MODEL}, settings=Settings(headings=4))


@pytest.fixture(scope="module")
def interleave():
    """(instance, plan): the interleave bench and a CP-SAT plan of it (the best within 10 s) in which
    A drills A1, A2 and B drills B1, B2, B3 (forbid rules of a copy of the instance fix the split)."""
    from dataclasses import replace
    from dp3_cp.cp.solve import solve_cp
    from dp3_cp.instance import Rules
    inst = interleave_instance()
    ruled = replace(inst, rules=Rules(forbid={"A": frozenset({"B1", "B2", "B3"}), "B": frozenset({"A1", "A2"})}))
    res = solve_cp(ruled, time_limit=10.0, workers=1, seed=0)
    from dp3_cp.verify import verify
    assert res.plan is not None and verify(inst, res.plan) == []
    return inst, res.plan


@pytest.fixture(scope="session")
def builders():
    """The bench and plan builders of this file, for tests that draw their own benches (hypothesis)."""
    return {"crossing_instance": crossing_instance, "crossing_plan": crossing_plan,
            "lanes_instance": lanes_instance, "lanes_plan": lanes_plan}
