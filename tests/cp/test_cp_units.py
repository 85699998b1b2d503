"""CP planner parts that need no motion oracle: time scaling, the lower bound, the row sweep."""
from __future__ import annotations

import math
from pathlib import Path

from hypothesis import given, settings, strategies as st

from dp3_cp.cp import scaling
from dp3_cp.cp.bounds import lower_bound
from dp3_cp.cp.construct import assign_blocks, sweep_order
from dp3_cp.instance import Instance, Pose, Rig, Rules, Target, load_rig_model

MODELS = Path(__file__).resolve().parent.parent.parent / "models"


def _bench(targets, rigs, rules=Rules()) -> Instance:
    model = load_rig_model(MODELS / "pitviper-311.json")
    fence = ((-200.0, -200.0), (200.0, -200.0), (200.0, 200.0), (-200.0, 200.0))
    return Instance("unit", fence, tuple(targets), tuple(rigs), {model.name: model}, rules=rules)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=0.0, max_value=1e6, allow_nan=False))
def test_scaling_rounds_durations_up_and_bounds_down(s):
    assert scaling.seconds(scaling.up(s)) >= s - 1e-9
    assert scaling.seconds(scaling.down(s)) <= s + 1e-9
    assert scaling.up(s) - scaling.down(s) in (0, 1)


def test_bound_of_one_hole_is_the_straight_legs_plus_nominal_dwell():
    t = Target("T1", 0.0, 0.0, 15.0)
    rig = Rig("R1", "pitviper-311", Pose.from_deg(-40.0, 0.0, 0.0), Pose.from_deg(30.0, 0.0, 0.0))
    inst = _bench([t], [rig])
    m = inst.models["pitviper-311"]
    expected = (40.0 + 30.0) / max(m.max_speed, m.reverse_speed) + m.level_s + m.drill_time(15.0) + m.delevel_s
    b = lower_bound(inst)
    assert not b.infeasible
    assert expected - 0.2 <= b.ttc_s <= expected + 1e-9


def test_bound_balances_the_work_over_the_rigs():
    targets = [Target(f"T{k}", 16.0 * k, 0.0, 15.0) for k in range(5)]
    rigs = [Rig(f"R{k}", "pitviper-311", Pose.from_deg(-30.0, 10.0 * k, 0.0), Pose.from_deg(-30.0, 10.0 * k + 5, 0.0))
            for k in range(2)]
    inst = _bench(targets, rigs)
    m = inst.models["pitviper-311"]
    dwell = m.level_s + m.drill_time(15.0) + m.delevel_s
    b = lower_bound(inst)
    assert b.ttc_s >= 3 * dwell  # five equal holes on two rigs: one rig drills three
    assert b.ttc_s < 5 * dwell


def test_bound_reports_a_hole_no_rig_may_drill():
    t = Target("T1", 0.0, 0.0, 15.0)
    rig = Rig("R1", "pitviper-311", Pose.from_deg(-40.0, 0.0, 0.0), Pose.from_deg(30.0, 0.0, 0.0))
    inst = _bench([t], [rig], Rules(forbid={"R1": frozenset({"T1"})}))
    assert lower_bound(inst).infeasible


def test_row_sweep_is_a_serpentine_split_into_contiguous_blocks():
    targets = [Target(f"T{r}{c}", 16.0 * c, 14.0 * r, 15.0) for r in range(3) for c in range(4)]
    rigs = [Rig("R1", "pitviper-311", Pose.from_deg(-30.0, 0.0, 0.0), Pose.from_deg(-30.0, 5.0, 0.0)),
            Rig("R2", "pitviper-311", Pose.from_deg(-30.0, 28.0, 0.0), Pose.from_deg(-30.0, 33.0, 0.0))]
    inst = _bench(targets, rigs)
    order = sweep_order(inst)
    assert sorted(order) == sorted(t.id for t in targets)
    rows = [o[1] for o in order]  # row digit of the id
    assert rows == sorted(rows) or rows == sorted(rows, reverse=True)
    pos = {t.id: (t.x, t.y) for t in targets}
    steps = [math.dist(pos[a], pos[b]) for a, b in zip(order[:-1], order[1:])]
    assert max(steps) <= 16.0 + 1e-9  # serpentine: row ends join their neighbours
    blocks = assign_blocks(inst, order)
    assert sorted(len(b) for b in blocks.values()) == [6, 6]
    assert sorted(h for b in blocks.values() for h in b) == sorted(order)
    assert blocks["R1"][0][1] == "0" or blocks["R1"][-1][1] == "0"  # R1 (bottom) sweeps the bottom half
