"""Shared fixtures of the robust-run tests: the tiny8 bench and a CP-SAT plan of it (its first verified plan,
motion tables from the git-ignored disk cache), both once per session."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from dp3_cp.instance import load_instance
from dp3_cp.plan import Move, Plan, RigPlan
from dp3_cp.verify import verify

ROOT = Path(__file__).resolve().parents[2]
CACHE = ROOT / ".dp3_cache" / "oracle"


@pytest.fixture(scope="session")
def tiny8():
    """(instance, plan): tiny8 and its first verified CP-SAT plan."""
    from dp3_cp.cp.solve import solve_cp
    from dp3_cp.motion.oracle import Oracle

    inst = load_instance(ROOT / "instances" / "tiny8.json")
    oracle = Oracle(inst, cache_dir=CACHE)
    for rig in inst.rigs:
        oracle.table(rig.id)
    res = solve_cp(inst, time_limit=60.0, oracle=oracle, target_ttc_s=math.inf)
    assert res.plan is not None, res.summary()
    assert verify(inst, res.plan) == []
    return inst, res.plan


def broken(plan: Plan) -> Plan:
    """``plan`` with the first move of its first rig pushed 400 m east past its middle (off the bench)."""
    rp = plan.rigs[0]
    k = next(i for i, leg in enumerate(rp.legs) if isinstance(leg, Move))
    mv = rp.legs[k]
    path = mv.path.copy()
    path[len(path) // 2:-1, 1] += 400.0
    legs = list(rp.legs)
    legs[k] = Move(mv.origin, mv.dest, path)
    return Plan(plan.instance, plan.ttc_s, (RigPlan(rp.id, tuple(legs)),) + plan.rigs[1:], plan.solver)
