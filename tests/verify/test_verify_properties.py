"""Properties of the verifier: validity does not depend on where the bench lies or on the speed
below the limits; time-compressing a move beyond the limit is always caught."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from dp3_cp.instance import Pose
from dp3_cp.plan import Activity, Move, Plan, RigPlan
from dp3_cp.verify import verify


def transform(instance, plan, dx: float, dy: float, k: int):
    """The bench and plan moved by (dx, dy) m and turned by k * 45 deg about the origin."""
    a = k * math.pi / 4
    c, s = math.cos(a), math.sin(a)

    def pt(x, y):
        return (c * x - s * y + dx, s * x + c * y + dy)

    def pose(p: Pose) -> Pose:
        return Pose(*pt(p.x, p.y), p.heading + a)
    inst = replace(instance, geofence=tuple(pt(*q) for q in instance.geofence),
                   targets=tuple(replace(t, x=pt(t.x, t.y)[0], y=pt(t.x, t.y)[1]) for t in instance.targets),
                   rigs=tuple(replace(r, start=pose(r.start), park=pose(r.park)) for r in instance.rigs))
    rigs = []
    for r in plan.rigs:
        legs = []
        for leg in r.legs:
            if isinstance(leg, Move):
                q = leg.path.copy()
                x, y = leg.path[:, 1], leg.path[:, 2]
                q[:, 1], q[:, 2] = c * x - s * y + dx, s * x + c * y + dy
                q[:, 3] = leg.path[:, 3] + a
                legs.append(Move(leg.origin, leg.dest, q))
            else:
                legs.append(leg)
        rigs.append(replace(r, legs=tuple(legs)))
    return inst, replace(plan, rigs=tuple(rigs))


@settings(max_examples=12, deadline=None)
@given(dx=st.floats(-5e4, 5e4), dy=st.floats(-5e4, 5e4), k=st.integers(0, 7))
def test_valid_plan_stays_valid_when_moved_and_turned(bench2, plan2, dx, dy, k):
    inst, plan = transform(bench2, plan2, dx, dy, k)
    assert verify(inst, plan) == []


@settings(max_examples=12, deadline=None)
@given(leg=st.sampled_from([0, 4, 8, 12]), slow=st.floats(1.0, 3.0), fast=st.floats(1.01, 3.0))
def test_speed_scaling(bench1, plan1, leg, slow, fast):
    """Slowing a move down (later legs shifted) keeps the plan valid; speeding it up is caught."""
    r = plan1.rig("R1")

    def scaled(f: float) -> Plan:
        mv = r.legs[leg]
        q = mv.path.copy()
        q[:, 0] = q[0, 0] + (q[:, 0] - q[0, 0]) / f
        shift = q[-1, 0] - mv.t_end
        legs = list(r.legs[:leg]) + [Move(mv.origin, mv.dest, q)]
        for later in r.legs[leg + 1:]:
            if isinstance(later, Move):
                p = later.path.copy()
                p[:, 0] += shift
                legs.append(Move(later.origin, later.dest, p))
            else:
                legs.append(Activity(later.kind, later.target, later.t_start + shift, later.t_end + shift))
        return replace(plan1, rigs=(RigPlan("R1", tuple(legs)),), ttc_s=legs[-1].t_end)
    assert verify(bench1, scaled(1.0 / slow)) == []
    assert "speed" in {v.rule for v in verify(bench1, scaled(fast))}


def test_plan_file_rounding_keeps_dense_samples_valid(bench1, plan1, tmp_path):
    """Samples 0.1 ms apart at full reverse speed survive the plan file's 6-decimal rounding
    (rule 13 spares 3e-6 m of chord); the same move 1 % too fast is still caught after the round trip."""
    from dp3_cp.plan import load_plan, save_plan
    inst, plan = transform(bench1, plan1, 12345.6789012, -2345.6789012, 1)
    r = plan.rig("R1")
    k = next(i for i, leg in enumerate(r.legs) if isinstance(leg, Move) and leg.path[0, 4] < 0)
    q = r.legs[k].path
    v = np.hypot(*(q[1, 1:3] - q[0, 1:3])) / (q[1, 0] - q[0, 0])
    assert v == pytest.approx(inst.model_of("R1").reverse_speed, rel=1e-9)  # full reverse speed
    n = int(np.argmax(q[:, 4] > 0)) or len(q)  # the reverse stretch at the start
    rows = []
    for i in range(n - 1):  # after each of its samples, one more 0.1 ms later
        rows += [q[i], q[i] + 0.1e-3 / (q[i + 1, 0] - q[i, 0]) * (q[i + 1] - q[i])]
    dense = np.vstack(rows + [q[n - 1:]])

    def with_path(p: np.ndarray) -> Plan:
        legs = list(r.legs)
        legs[k] = Move(r.legs[k].origin, r.legs[k].dest, p)
        return replace(plan, rigs=(RigPlan("R1", tuple(legs)),))
    fast = dense.copy()
    fast[2:, 0] -= (fast[2, 0] - fast[1, 0]) * 0.01 / 1.01  # one 0.25 m stretch 1 % faster, later legs as before
    for p, ok in ((dense, True), (fast, False)):
        save_plan(with_path(p), tmp_path / f"p{ok}.json")
        back = load_plan(tmp_path / f"p{ok}.json")
        rules = {v.rule for v in verify(inst, back)}
        assert (rules == set()) if ok else ("speed" in rules), rules
