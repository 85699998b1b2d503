"""``dp3 bench stn``: the plan-shaped network, the simulated 1 Hz execution, the CLI."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from dp3_cp.bench.stn import simulate, synthetic_network
from dp3_cp.cli.main import main
from dp3_cp.instance import load_rig_model
from dp3_cp.stn import ORIGIN
from dp3_cp.stn.reference import reference_times

ROOT = Path(__file__).resolve().parent.parent
MODEL = load_rig_model(ROOT / "models" / "pitviper-311.json")


def test_synthetic_network_is_plan_shaped():
    net = synthetic_network(400, 3, MODEL, seed=1)
    stn = net.stn
    assert 350 <= stn.n_points <= 450
    assert sorted(net.chains) == ["R1", "R2", "R3"]
    chained = [p for c in net.chains.values() for p in c]
    assert len(chained) == len(set(chained)) == stn.n_points - 2  # all but origin and ttc
    # drilling time from the model's drill rate: 12-18 m at 1.5 m/min
    drills = [net.min_s[stn.point(n)] for n in (stn.name(p) for p in chained) if n.endswith("drill.end")]
    assert drills and all(12 / MODEL.drill_rate * 60 - 1e-9 <= d <= 18 / MODEL.drill_rate * 60 + 1e-9
                          for d in drills)
    # the TTC point is the latest chain end; cross-rig precedences exist
    ends = [stn.earliest(c[-1]) for c in net.chains.values()]
    assert stn.earliest(net.ttc_point) == max(ends)
    rig_of = {p: r for r, c in net.chains.items() for p in c}
    cross = [k for _, k in stn.constraints() if k.a in rig_of and k.b in rig_of and rig_of[k.a] != rig_of[k.b]]
    assert len(cross) > 10


@pytest.mark.parametrize("batched", [True, False])
def test_simulated_execution_is_consistent_to_the_end(batched):
    net = synthetic_network(200, 2, MODEL, seed=3)
    stn = net.stn
    planned_ttc = stn.earliest(net.ttc_point)
    n_ticks, records = simulate(net, 100_000, noise=0.3, seed=3, batched=batched)
    assert records and n_ticks < 100_000  # ran to completion
    chained = [p for c in net.chains.values() for p in c]
    assert all(stn.is_fixed(p) for p in chained)
    times = stn.earliest_times()
    for _, k in stn.constraints():  # the executed times satisfy every constraint
        if k.a == ORIGIN or k.b == net.ttc_point:
            continue
        assert k.lb - 1e-9 <= times[k.b] - times[k.a] <= k.ub + 1e-9
    ok, est, _ = reference_times(stn.n_points, [(k.a, k.b, k.lb, k.ub) for _, k in stn.constraints()])
    assert ok
    np.testing.assert_allclose(times, est, atol=1e-6)
    final = stn.earliest(net.ttc_point)
    assert final == max(times[c[-1]] for c in net.chains.values())
    assert final >= planned_ttc  # actual durations are never below the minimum


def test_batched_and_one_by_one_agree():
    a = synthetic_network(300, 3, MODEL, seed=5)
    b = synthetic_network(300, 3, MODEL, seed=5)
    ra = simulate(a, 2000, 0.2, 5, batched=True)[1]
    rb = simulate(b, 2000, 0.2, 5, batched=False)[1]
    assert [r.posts for r in ra] == [r.posts for r in rb]
    np.testing.assert_array_equal(a.stn.earliest_times(), b.stn.earliest_times())
    np.testing.assert_array_equal(a.stn.latest_times(), b.stn.latest_times())


def test_cli_prints_figures_and_reference_agrees(capsys):
    assert main(["bench", "stn", "--points", "300", "--rigs", "3", "--ticks", "900",
                 "--ref-ticks", "5", "--fw-steps", "3"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"\d+ time points, \d+ constraints", out)
    assert re.search(r"median [\d.]+ ms, p90 [\d.]+ ms, p99 [\d.]+ ms", out)
    assert "ratio" in out and "Floyd-Warshall from scratch" in out
    diff = float(re.search(r"earliest times agree to ([\d.e+-]+) s", out).group(1))
    assert diff < 1e-6


def test_cli_bad_input(capsys, tmp_path):
    assert main(["bench", "stn", "--points", "5"]) == 2
    assert "--points" in capsys.readouterr().err
    assert main(["bench", "stn", "--model", "no-such-rig"]) == 2
    assert "no-such-rig" in capsys.readouterr().err
    assert main(["bench", "stn", "--plan", str(tmp_path / "none.json"), str(tmp_path / "none2.json")]) == 2


def _row_plan():
    """Two rigs, each backing along its own row of holes, then to park (a hand-built plan)."""
    from dp3_cp.instance import Instance, Pose, Rig, Target
    from dp3_cp.plan import PARK, START, Move, Plan, RigPlan
    from dp3_cp.verify.sampling import continue_from, hold, nominal_dwell, straight_path

    rows = {"R1": [("T1", 32.0), ("T2", 16.0), ("T3", 0.0)], "R2": [("T4", 32.0), ("T5", 16.0)]}
    targets, rigs = [], []
    for k, (rid, holes) in enumerate(rows.items()):
        y = 20.0 * k
        targets += [Target(tid, x, y, 15.0) for tid, x in holes]
        rigs.append(Rig(rid, MODEL.name, Pose(52.0, y, 0.0), Pose(min(x for _, x in holes) - 4.0, y, 0.0)))
    inst = Instance(name="stn-rows", geofence=((-45.0, -8.0), (60.0, -8.0), (60.0, 28.0), (-45.0, 28.0)),
                    targets=tuple(targets), rigs=tuple(rigs), models={MODEL.name: MODEL})
    plans = []
    for rig in inst.rigs:
        legs, x, t, here = [], rig.start.x, 0.0, START
        for tid, hx in rows[rig.id]:
            path = straight_path(x, rig.start.y, 0.0, hx - x, t, MODEL)
            legs.append(Move(here, tid, path))
            t = path[-1, 0]
            legs += nominal_dwell(tid, t, MODEL, inst.drill_time(tid, MODEL))
            t, x, here = legs[-1].t_end, hx, tid
        back = straight_path(x, rig.start.y, 0.0, rig.park.x - 4.0 - x, t, MODEL)
        legs.append(Move(here, PARK, continue_from(hold(back, MODEL.gear_change_s), 4.0, MODEL)))
        plans.append(RigPlan(rig.id, tuple(legs)))
    ttc = max(r.t_end for r in plans)
    return inst, Plan(inst.name, ttc, tuple(plans), {"name": "hand-built"})


def test_cli_on_a_plan(capsys, tmp_path):
    pytest.importorskip("dp3_cp.execute.plan_stn")
    from dp3_cp.instance import save_instance
    from dp3_cp.plan import save_plan
    from dp3_cp.verify import verify

    inst, plan = _row_plan()
    assert verify(inst, plan) == []
    save_instance(inst, tmp_path / "bench.json")
    save_plan(plan, tmp_path / "plan.json")
    assert main(["bench", "stn", "--plan", str(tmp_path / "plan.json"), str(tmp_path / "bench.json"),
                 "--ticks", "6000", "--ref-ticks", "4", "--fw-steps", "2"]) == 0
    out = capsys.readouterr().out
    assert "plan plan.json of stn-rows: 2 rigs, 5 holes" in out
    start_ttc = float(re.search(r"TTC estimate (\d+) s at the start", out).group(1))
    assert start_ttc == pytest.approx(plan.ttc_s, abs=1.0)  # a wait-free plan: its own times
    diff = float(re.search(r"earliest times agree to ([\d.e+-]+) s", out).group(1))
    assert diff < 1e-6
