"""Tiny benches built in code and valid plans on them, for the verifier tests.

Holes lie in rows along x; every rig keeps heading 0 deg and backs straight
from its start into the first hole, from hole to hole, and out of the last
hole towards park (with a stop and a short forward drive, so that the plan
holds a gear change). Rig model: models/pitviper-311.json.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from dp3_cp.instance import Instance, Pose, Rig, Rules, Target, load_rig_model
from dp3_cp.plan import PARK, START, Move, Plan, RigPlan
from dp3_cp.verify.sampling import continue_from, hold, nominal_dwell, straight_path

ROOT = Path(__file__).resolve().parents[2]
MODEL = load_rig_model(ROOT / "models" / "pitviper-311.json")


def make_bench(rows: dict[str, list[tuple[str, float]]], *, name: str = "verify-bench",
               rules: Rules = Rules(), geofence=None, obstacles=()) -> Instance:
    """One row per rig at y = 0, 20, 40...; ``rows[rig] = [(target id, x), ...]`` in drilling order."""
    targets, rigs = [], []
    for k, (rid, holes) in enumerate(rows.items()):
        y = 20.0 * k
        targets += [Target(tid, x, y, 15.0) for tid, x in holes]
        xs = [x for _, x in holes]
        start = Pose(max(xs) + 20.0, y, 0.0)
        park = Pose(min(xs) - 4.0, y, 0.0)
        rigs.append(Rig(rid, MODEL.name, start, park))
    if geofence is None:
        ymax = 20.0 * (len(rows) - 1)
        geofence = ((-45.0, -8.0), (60.0, -8.0), (60.0, ymax + 8.0), (-45.0, ymax + 8.0))
    return Instance(name=name, geofence=tuple(geofence), targets=tuple(targets), rigs=tuple(rigs),
                    models={MODEL.name: MODEL}, rules=rules, obstacles=tuple(obstacles))


def rig_legs(instance: Instance, rid: str, holes: list[str], t0: float = 0.0) -> list:
    """Legs of a rig that backs from hole to hole along its row, then to park via a gear change."""
    rig = instance.rig(rid)
    m = instance.models[rig.model]
    legs: list = []
    x, y, t, here = rig.start.x, rig.start.y, t0, START
    for tid in holes:
        tg = instance.target(tid)
        path = straight_path(x, y, 0.0, tg.x - x, t, m)
        legs.append(Move(here, tid, path))
        t = path[-1, 0]
        legs += nominal_dwell(tid, t, m, instance.drill_time(tid, m))
        t = legs[-1].t_end
        x, here = tg.x, tid
    back = straight_path(x, y, 0.0, rig.park.x - 4.0 - x, t, m)
    path = continue_from(hold(back, m.gear_change_s), 4.0, m)
    legs.append(Move(here, PARK, path))
    return legs


def make_plan(instance: Instance, routes: dict[str, list[str]], *, executed: bool = False,
              removed: dict[str, float] | None = None) -> Plan:
    rigs = []
    for rid, holes in routes.items():
        legs = tuple(rig_legs(instance, rid, holes))
        rigs.append(RigPlan(rid, legs, (removed or {}).get(rid)))
    ttc = max(max(leg.t_end for leg in r.legs) for r in rigs)
    return Plan(instance.name, ttc, tuple(rigs), {"name": "hand-built"}, executed)


ROWS1 = {"R1": [("T1", 32.0), ("T2", 16.0), ("T3", 0.0)]}
ROWS2 = {"R1": [("T1", 32.0), ("T2", 16.0), ("T3", 0.0)], "R2": [("T4", 32.0), ("T5", 16.0)]}


@pytest.fixture(scope="session")
def model():
    return MODEL


@pytest.fixture(scope="session")
def bench1() -> Instance:
    return make_bench(ROWS1, name="verify-1rig")


@pytest.fixture(scope="session")
def plan1(bench1) -> Plan:
    return make_plan(bench1, {"R1": ["T1", "T2", "T3"]})


@pytest.fixture(scope="session")
def bench2() -> Instance:
    return make_bench(ROWS2, name="verify-2rig")


@pytest.fixture(scope="session")
def plan2(bench2) -> Plan:
    return make_plan(bench2, {"R1": ["T1", "T2", "T3"], "R2": ["T4", "T5"]})


@pytest.fixture(scope="session")
def builders():
    """The module's builders, for tests that make their own variants."""
    return {"make_bench": make_bench, "make_plan": make_plan, "rig_legs": rig_legs, "ROWS1": ROWS1,
            "ROWS2": ROWS2}
