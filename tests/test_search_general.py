"""The search beyond the regular benches: the rules, jittered and rotated rows, a scatter without rows,
and a named diagnosis where it is stuck. Every plan goes through the verifier."""
from __future__ import annotations

import math

import numpy as np

import pytest

from dp3_cp.generate import GeneratorParams, Margins, generate
from dp3_cp.instance import load_instance
from dp3_cp.plan import Plan
from dp3_cp.result import FEASIBLE, NO_PLAN
from dp3_cp.search import solve_search
from dp3_cp.verify import verify


def _plan_ok(inst, res) -> Plan:
    assert res.status == FEASIBLE, res.diagnosis
    assert res.plan is not None and verify(inst, res.plan) == []
    drilled = sorted(h for r in res.plan.rigs for h in r.drilled())
    assert drilled == sorted(t.id for t in inst.targets)
    return res.plan


def test_search_keeps_every_rule(instances_dir):
    inst = load_instance(instances_dir / "tiny_rules.json")  # drill_last T004, R2 not T001, T002 at 0/180
    plan = _plan_ok(inst, solve_search(inst, time_limit=60, seed=0))
    drills = plan.drill_legs()  # target -> (rig, drill activity)
    assert all(drills["T004"][1].t_start >= d.t_start for _, d in drills.values())
    assert drills["T001"][0] != "R2"
    arrivals = {m.dest: float(m.path[-1, 3]) for r in plan.rigs for m in r.moves() if m.dest != "park"}
    assert round(math.degrees(arrivals["T002"])) % 360 in (0, 180)


def test_search_plans_a_jittered_rotated_bench():
    inst = generate(GeneratorParams(name="jit_rot", holes_per_row=(3, 3), jitter=1.5, rotation_deg=25.0, seed=4,
                                    margins=Margins(x_min=26.0, y_min=26.0, y_max=26.0)))
    res = solve_search(inst, time_limit=90, seed=0)
    _plan_ok(inst, res)
    assert res.stats["structured_rows"] is True


def scatter(seed: int = 1, n: int = 9):
    """A bench of ``n`` holes at random (at least 14 m apart) in a 48 x 29 m box, one rig."""
    import numpy as np

    from dp3_cp.generate import instance_doc
    from dp3_cp.instance import parse_instance

    base = generate(GeneratorParams(name="scatter", holes_per_row=(4, 4, 4),
                                    margins=Margins(x_min=24.0, y_min=24.0, y_max=24.0)))
    rng = np.random.default_rng(seed)
    pts: list = []
    while len(pts) < n:
        p = rng.uniform(0, 48, 2) * (1, 0.6)
        if all(np.hypot(*(p - q)) >= 14 for q in pts):
            pts.append(p)
    doc = instance_doc(base)
    doc["targets"] = [dict(t, x=round(float(p[0]), 3), y=round(float(p[1]), 3))
                      for t, p in zip(doc["targets"], pts)]
    return parse_instance(doc, "scatter")


def test_search_sweeps_a_scatter_without_rows():
    """Holes at random: the topology says there are no rows, the search says so and plans by sweep bands."""
    inst = scatter()
    res = solve_search(inst, time_limit=90, seed=0)
    _plan_ok(inst, res)
    assert res.stats["structured_rows"] is False
    assert any("no row structure" in d for d in res.diagnosis)


def test_a_stuck_search_names_the_sub_problem(instances_dir):
    """Every rig forbidden from T002: allocation has no value, and the diagnosis says so."""
    inst = generate(GeneratorParams(name="forbidden", holes_per_row=(2,), rigs=1,
                                    rules={"forbid": {"R1": ["T002"]}}))
    res = solve_search(inst, time_limit=60, seed=0)
    assert res.status == NO_PLAN and res.plan is None
    assert any("stuck in allocation: no rig may drill T002 (rules.forbid)" in d for d in res.diagnosis), \
        res.diagnosis


def test_a_motion_dead_end_names_the_hole():
    """A hole whose only allowed heading puts the rig across the fence: motion names it."""
    inst = generate(GeneratorParams(name="walled", holes_per_row=(2,), margins=Margins(x_min=10.0),
                                    rules={"headings": {"T001": [0]}}))
    res = solve_search(inst, time_limit=60, seed=0)
    assert res.status == NO_PLAN
    # both directions name it: forward (reached from ...) and backward (leads to ...)
    for direction in ("forward", "backward"):
        assert any(d.startswith(f"{direction}: stuck in motion: no allowed heading of T001 (1)")
                   for d in res.diagnosis), res.diagnosis


@pytest.mark.parametrize("rot", [0.0, 33.0])
def test_rows_of_jittered_and_curved_benches(rot):
    """Topology only (no oracle): jitter of 3 m on 16 m spacing and an arched row still give the rows."""
    from dp3_cp.topology import instance_rows

    inst = generate(GeneratorParams(name="j", holes_per_row=(8, 8, 8), jitter=3.0, rotation_deg=rot, seed=2))
    _, rows = instance_rows(inst)
    assert rows.structured and sorted(len(r) for r in rows.rows) == [8, 8, 8]
    gap = (math.degrees(rows.direction) - rot) % 180.0
    assert min(gap, 180.0 - gap) < 10.0


def test_rows_of_an_arched_pattern():
    """Rows bent into an arch (sagitta 10 m over 112 m) chain into their true rows."""
    import numpy as np

    from dp3_cp.topology import find_rows, neighbour_graph

    ids, pts, truth = [], [], []
    for k in range(3):
        row = []
        for i in range(8):
            x = i * 16.0 + (8.0 if k % 2 else 0.0)
            ids.append(f"H{k}_{i}")
            pts.append((x, k * 14.0 + 10.0 * (1 - ((x - 60.0) / 60.0) ** 2)))
            row.append(ids[-1])
        truth.append(row)
    rows = find_rows(neighbour_graph(ids, np.array(pts)))
    assert rows.structured
    assert sorted(tuple(sorted(r)) for r in rows.rows) == sorted(tuple(sorted(r)) for r in truth)


def test_rows_bent_past_any_one_axis_come_from_the_holes_listed_order():
    """Rows on arcs sweeping about 84 deg (c07's layout): no single axis chains them, and the
    straight diagonals of the square grid at the arcs' feet look like rows; the listed order, row
    by row as drill plans number holes, gives the true rows. Holes listed in a shuffled order
    give no rows that way: the geometric result (sweep bands) stays."""
    import random

    from dp3_cp.instance import Instance
    from dp3_cp.topology import instance_rows, listed_rows, row_structure

    params = GeneratorParams(name="arch", holes_per_row=(14,) * 5, pattern="square", spacing=16.0, burden=14.0,
                             arc_radius=131.5, seed=350)
    inst = generate(params)
    truth = [tuple(t.id for t in inst.targets[k * 14:(k + 1) * 14]) for k in range(5)]
    _, rows = instance_rows(inst)
    assert rows.structured
    assert sorted(tuple(sorted(r)) for r in rows.rows) == sorted(tuple(sorted(r)) for r in truth)
    for row in rows.rows:  # in order along the arc, every row the same way round
        k = next(j for j, t in enumerate(truth) if set(t) == set(row))
        assert list(row) in (list(truth[k]), list(truth[k])[::-1])
    assert len({row[0] in {t[0] for t in truth} for row in rows.rows}) == 1
    shuffled = list(inst.targets)
    random.Random(1).shuffle(shuffled)
    mixed = Instance(name="mixed", geofence=inst.geofence, targets=tuple(shuffled), rigs=inst.rigs,
                     models=inst.models, settings=inst.settings)
    pos = {t.id: np.array([t.x, t.y]) for t in shuffled}
    assert not row_structure(listed_rows(pos), len(shuffled), pos, 6)
    _, rows = instance_rows(mixed)
    assert not rows.structured


def test_the_search_asks_a_quick_oracle_for_hole_steps_whatever_oracle_it_is_given(instances_dir):
    """dp3 solve and dp3 bench corpus --cache-dir pass an Oracle with its tables: the search keeps it
    for the start and park motions and asks the quick one (the tables' limits) for hole-to-hole
    steps, as it does with no oracle given; any other oracle is used as it is."""
    from dp3_cp.instance import load_instance
    from dp3_cp.motion.oracle import Oracle, OracleParams
    from dp3_cp.search.solve import HoleStepOracle, default_oracle

    inst = load_instance(instances_dir / "tiny1.json")
    given = Oracle(inst)
    wrapped = default_oracle(inst, given)
    assert isinstance(wrapped, HoleStepOracle) and wrapped.full is given
    base = OracleParams()
    assert (wrapped.quick.params.max_tier, wrapped.quick.params.max_checks) == (base.table_max_tier,
                                                                              base.table_max_checks)
    assert isinstance(default_oracle(inst), HoleStepOracle)
    assert default_oracle(inst, wrapped) is wrapped
    deep = Oracle(inst, params=OracleParams(max_tier=base.max_tier + 1))
    assert default_oracle(inst, deep) is deep
