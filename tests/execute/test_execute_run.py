"""The 1 Hz executive and simulator: verified executed plans under noise and contingencies,
contingencies applied as asked, a resumed run identical to an uninterrupted one."""
from __future__ import annotations

import json

import numpy as np
import pytest

from dp3_cp.errors import InputError
from dp3_cp.execute.contingency import Breakdown, Delay, Stop, parse_all, parse_breakdown, parse_delay, parse_stop
from dp3_cp.execute.records import read_log, read_ttc_csv, write_ttc_csv
from dp3_cp.execute.run import RunSettings, simulate
from dp3_cp.plan import Activity, Move


def _drill(plan, rig, hole) -> Activity:
    return next(a for a in plan.rig(rig).activities() if a.kind == "drill" and a.target == hole)


def _move_to(plan, rig, dest) -> Move:
    return next(m for m in plan.rig(rig).moves() if m.dest == dest)


def test_nominal_run_reproduces_the_plan_and_verifies(crossing):
    inst, make = crossing
    from dp3_cp.verify import verify
    res = simulate(inst, make(), RunSettings())
    assert res.completed and verify(inst, res.executed) == []
    assert res.executed.executed
    # the executive lets B go as soon as A has cleared its way (released at the next tick)
    assert res.planned_ttc <= res.final_ttc <= res.planned_ttc + 2.0
    assert res.final_ttc < make().ttc_s
    assert res.history[-1][1] == pytest.approx(res.final_ttc)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_noisy_runs_verify_and_never_tram_faster(crossing, seed):
    inst, make = crossing
    from dp3_cp.verify import verify
    plan = make()
    res = simulate(inst, plan, RunSettings(seed=seed, noise=0.3))
    ex = res.executed
    assert verify(inst, ex) == []
    assert sorted(ex.drill_legs()) == ["A1", "A2", "B1"]
    for rp in plan.rigs:
        for m in rp.moves():
            em = _move_to(ex, rp.id, m.dest)
            assert em.t_end - em.t_start >= (m.t_end - m.t_start) - 1e-6
    assert res.final_ttc != pytest.approx(res.planned_ttc)


def test_a_drilling_delay_lengthens_that_drill_and_the_ttc(crossing):
    inst, make = crossing
    from dp3_cp.verify import verify
    base = simulate(inst, make(), RunSettings())
    res = simulate(inst, make(), RunSettings(contingencies=(Delay("A", "A1", "drill", 100.0),)))
    assert verify(inst, res.executed) == []
    d0, d1 = _drill(base.executed, "A", "A1"), _drill(res.executed, "A", "A1")
    assert (d1.t_end - d1.t_start) - (d0.t_end - d0.t_start) == pytest.approx(100.0)
    # B waits for A, so the whole fleet finishes 100 s later
    assert res.final_ttc - base.final_ttc == pytest.approx(100.0, abs=1.0)
    assert max(v for _, v in res.history) >= base.final_ttc + 99.0


def test_a_move_delay_is_spread_over_the_move(crossing):
    inst, make = crossing
    from dp3_cp.verify import verify
    base = simulate(inst, make(), RunSettings())
    res = simulate(inst, make(), RunSettings(contingencies=(Delay("A", "A2", "move", 30.0),)))
    assert verify(inst, res.executed) == []
    m0, m1 = _move_to(base.executed, "A", "A2"), _move_to(res.executed, "A", "A2")
    assert (m1.t_end - m1.t_start) - (m0.t_end - m0.t_start) == pytest.approx(30.0, abs=1e-6)


def test_an_unplanned_stop_in_a_move_holds_the_pose(crossing):
    inst, make = crossing
    from dp3_cp.verify import verify
    res = simulate(inst, make(), RunSettings(contingencies=(Stop("A", 20.0, 30.0),)))
    assert verify(inst, res.executed) == []
    path = _move_to(res.executed, "A", "A1").path
    ds = np.hypot(np.diff(path[:, 1]), np.diff(path[:, 2]))
    dt = np.diff(path[:, 0])
    still = dt[ds < 1e-9]
    assert still.max() == pytest.approx(30.0)
    i = int(np.argmax(np.where(ds < 1e-9, dt, 0.0)))
    assert path[i, 0] >= 20.0 and path[i, 0] <= 21.0   # halted at the next sample after t = 20 s
    assert any("stop A" in text for _, text in res.contingency_log)


def test_an_unplanned_stop_while_drilling_pauses_the_drill(crossing):
    inst, make = crossing
    base = simulate(inst, make(), RunSettings())
    res = simulate(inst, make(), RunSettings(contingencies=(Stop("A", 300.0, 50.0),)))
    from dp3_cp.verify import verify
    assert verify(inst, res.executed) == []
    d0, d1 = _drill(base.executed, "A", "A1"), _drill(res.executed, "A", "A1")
    assert (d1.t_end - d1.t_start) - (d0.t_end - d0.t_start) == pytest.approx(50.0)


def test_a_resumed_run_ends_identical_to_an_uninterrupted_one(crossing, tmp_path):
    inst, make = crossing
    plan = make()
    settings = RunSettings(seed=7, noise=0.2, contingencies=(Delay("A", "A2", "drill", 40.0), Stop("B", 1900.0, 25.0)))
    full_log, cut_log = tmp_path / "full.jsonl", tmp_path / "cut.jsonl"
    full = simulate(inst, plan, settings, log_path=full_log)
    part = simulate(inst, plan, settings, log_path=cut_log, stop_after_ticks=900)
    assert not part.completed and part.ticks == 900
    with open(cut_log, "ab") as fh:            # killed in the middle of writing a line
        fh.write(b'{"t": 900.0, "events": [{"e": "sta')
    rest = simulate(inst, plan, settings, resume=cut_log)
    assert rest.completed and rest.ticks == full.ticks - 900
    assert json.dumps(rest.executed.to_json()) == json.dumps(full.executed.to_json())
    assert rest.history == full.history
    assert cut_log.read_bytes() == full_log.read_bytes()
    content = read_log(full_log)
    assert len(content.ticks) == full.ticks and content.header["settings"]["seed"] == 7


def test_resume_refuses_a_log_of_other_settings(crossing, tmp_path):
    inst, make = crossing
    log = tmp_path / "ev.jsonl"
    simulate(inst, make(), RunSettings(seed=1, noise=0.1), log_path=log, stop_after_ticks=10)
    with pytest.raises(InputError, match="settings.seed"):
        simulate(inst, make(), RunSettings(seed=2, noise=0.1), resume=log)
    with pytest.raises(InputError, match="different plan"):
        simulate(inst, make(5000.0), RunSettings(seed=1, noise=0.1), resume=log)


def test_a_log_from_before_the_joint_replan_resumes_in_append_mode(crossing, tmp_path):
    inst, make = crossing
    log = tmp_path / "old.jsonl"
    settings = RunSettings(seed=3, noise=0.1, replan_mode="append")
    full = simulate(inst, make(), settings)
    simulate(inst, make(), settings, log_path=log, stop_after_ticks=20)
    lines = log.read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    del header["settings"]["replan_mode"]  # headers were written without it
    log.write_text(json.dumps(header) + "\n" + "".join(lines[1:]))
    with pytest.raises(InputError, match='settings.replan_mode: the log has "append"'):
        simulate(inst, make(), RunSettings(seed=3, noise=0.1), resume=log)
    rest = simulate(inst, make(), settings, resume=log)
    assert rest.completed and json.dumps(rest.executed.to_json()) == json.dumps(full.executed.to_json())


@pytest.mark.parametrize("t_break", [10.0, 300.0])
def test_a_breakdown_hands_the_holes_to_the_other_rig(lanes, t_break):
    inst, plan, planner, _ = lanes
    from dp3_cp.verify import verify
    res = simulate(inst, plan, RunSettings(seed=3, noise=0.1, contingencies=(Breakdown("A", t_break),)),
                   planner=planner)
    ex = res.executed
    assert verify(inst, ex) == []
    assert ex.rig("A").removed_at_s == t_break
    assert {h: r for h, (r, _) in ex.drill_legs().items() if h.startswith("A") and r == "B"} == {"A1": "B", "A2": "B"}
    if t_break == 300.0:   # A was drilling A1: its drill leg is cut short at the removal
        cut = _drill(ex, "A", "A1")
        assert cut.t_end == t_break
    assert any("re-planned A1, A2 for B" in n for n in res.notes)


def test_a_breakdown_without_replanning_leaves_holes_undrilled(lanes):
    inst, plan, _, _ = lanes
    from dp3_cp.verify import verify
    res = simulate(inst, plan, RunSettings(replan=False, contingencies=(Breakdown("A", 800.0),)))
    rules = {v.rule for v in verify(inst, res.executed)}
    assert rules == {"drill-once"}          # A2 is never drilled; everything else holds
    assert any("A2" in n for n in res.notes)


def test_contingency_strings(crossing):
    inst, _ = crossing
    assert parse_delay("A:A1:drill:120", inst) == Delay("A", "A1", "drill", 120.0)
    assert parse_delay("B:park:move:5", inst) == Delay("B", "park", "move", 5.0)
    assert parse_stop("B:100:60.5", inst) == Stop("B", 100.0, 60.5)
    assert parse_breakdown("A:1500", inst) == Breakdown("A", 1500.0)
    bad = [("A:A1:dig:10", "KIND"), ("A:A1:drill", "RIG:HOLE:KIND:SECONDS"), ("Z:A1:drill:1", "unknown rig"),
           ("A:X9:drill:1", "unknown target"), ("A:A1:drill:-4", "non-negative"), ("A:A1:drill:soon", "number")]
    for text, why in bad:
        with pytest.raises(InputError, match=why):
            parse_delay(text, inst)
    for text in ["A:1", "A:x:3", "A:1:2:3"]:
        with pytest.raises(InputError):
            parse_stop(text, inst)
    with pytest.raises(InputError, match="more than once"):
        parse_all(breakdowns=["A:1", "A:2"], instance=inst)


def test_ttc_csv_round_trip(tmp_path):
    hist = [(0.0, 100.0), (1.0, 100.5), (2.0, 130.25)]
    write_ttc_csv(hist, tmp_path / "ttc.csv")
    assert read_ttc_csv(tmp_path / "ttc.csv") == hist


def test_delay_experiments_on_the_lanes_bench(lanes):
    from dp3_cp.execute.experiments import delay_experiments
    inst, plan, _, _ = lanes
    runs = delay_experiments(inst, plan, 300.0)
    from dp3_cp.verify import verify
    assert all(verify(inst, r.result.executed) == [] for r in runs)
    by = {r.delay.rig if r.delay else None: r for r in runs}
    assert by[None].increase_s == 0.0
    # B finishes last and shares nothing with A: its delay adds exactly to the TTC; A's is partly absorbed
    assert by["B"].increase_s == pytest.approx(300.0, abs=1e-6)
    assert 0.0 <= by["A"].increase_s < 300.0


def test_rebalancing_past_the_threshold_is_kept_only_if_it_helps(lanes, tmp_path):
    inst, plan, planner, park_path = lanes
    from dp3_cp.verify import verify
    delay = (Delay("A", "A1", "drill", 1000.0),)
    plain = simulate(inst, plan, RunSettings(contingencies=delay), planner=planner, park_path=park_path)
    st = RunSettings(contingencies=delay, replan_threshold=0.2)
    res = simulate(inst, plan, st, planner=planner, park_path=park_path, log_path=tmp_path / "ev.jsonl")
    # B would have to wait for A to back out past A2 first: handing A2 to B does not help, so it is refused
    assert any("kept the plan" in n for n in res.notes)
    assert verify(inst, res.executed) == []
    assert res.final_ttc == pytest.approx(plain.final_ttc)
    first = next(t for t, v in res.history if v > plain.planned_ttc * 1.2)
    assert any(n.startswith(f"t={first:.0f} s") for n in res.notes)
    # the decisions are in the log: a resumed run takes them again without planning
    part = tmp_path / "part.jsonl"
    simulate(inst, plan, st, planner=planner, park_path=park_path, log_path=part, stop_after_ticks=1300)
    rest = simulate(inst, plan, st, planner=planner, park_path=park_path, resume=part)
    assert json.dumps(rest.executed.to_json()) == json.dumps(res.executed.to_json())
