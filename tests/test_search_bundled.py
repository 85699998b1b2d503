"""The paper's search on the Table 1 benches (bench27, bench53, bench76): a verified plan drilling
every hole, with and without sequence patterns on the smallest."""
from __future__ import annotations

import pytest

from dp3_cp.instance import load_instance
from dp3_cp.result import FEASIBLE
from dp3_cp.search import solve_search
from dp3_cp.verify import verify


@pytest.mark.slow
@pytest.mark.parametrize("name,patterns", [("bench27", True), ("bench27", False), ("bench53", True),
                                           ("bench76", True)])
def test_search_plans_a_table1_bench(instances_dir, name, patterns):
    inst = load_instance(instances_dir / f"{name}.json")
    res = solve_search(inst, time_limit=240, patterns=patterns, seed=0)
    assert res.status == FEASIBLE, res.diagnosis
    assert verify(inst, res.plan) == []
    drilled = sorted(h for r in res.plan.rigs for h in r.drilled())
    assert drilled == sorted(t.id for t in inst.targets)
    assert res.stats["nodes"] >= len(inst.targets)  # at least one sequencing decision per hole
