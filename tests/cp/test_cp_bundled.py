"""CP-SAT on bundled Table 1 benches, stopped at the first verified plan (``target_ttc_s=inf``, no
improvement after it): the plan passes the verifier, drills every hole and respects the lower bound. The motion tables
are built (or read from the test cache) before the solver's clock starts."""
from __future__ import annotations

import math

import pytest

from dp3_cp.cp.solve import solve_cp
from dp3_cp.instance import load_instance
from dp3_cp.result import FEASIBLE, OPTIMAL
from dp3_cp.verify import verify

from .conftest import oracle_for

LIMIT_S = 240.0  #: generous: the run stops at its first verified plan, long before


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bench27", "bench76", "bench91"])  # (bench53: drawn as bench76 is)
def test_first_verified_plan_of_a_bundled_bench(instances_dir, name):
    inst = load_instance(instances_dir / f"{name}.json")
    res = solve_cp(inst, time_limit=LIMIT_S, target_ttc_s=math.inf, oracle=oracle_for(inst))
    assert res.status in (FEASIBLE, OPTIMAL), res.diagnosis
    assert verify(inst, res.plan) == []
    drilled = sorted(h for r in res.plan.rigs for h in r.drilled())
    assert drilled == sorted(t.id for t in inst.targets)
    assert res.lower_bound_s is not None and res.lower_bound_s <= res.ttc_s + 1e-6
    assert res.wall_s < LIMIT_S - 1.0  # ended on the target, not on the time limit
    assert sum(res.stats["stages"].values()) == 1  # ... at its first verified plan, whichever stage gave it
