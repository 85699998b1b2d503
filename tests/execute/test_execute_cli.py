"""``dp3 simulate``: outputs, printed TTCs, exit codes for bad contingencies and existing files."""
from __future__ import annotations

import json

from dp3_cp.cli.main import main
from dp3_cp.execute.records import read_log, read_ttc_csv
from dp3_cp.instance import save_instance
from dp3_cp.plan import load_plan, save_plan


def _files(tmp_path, crossing):
    inst, make = crossing
    ipath, ppath = tmp_path / "inst.json", tmp_path / "plan.json"
    save_instance(inst, ipath)
    save_plan(make(), ppath)
    return str(ipath), str(ppath)


def test_simulate_writes_the_executed_plan_log_and_ttc(tmp_path, crossing, capsys):
    ipath, ppath = _files(tmp_path, crossing)
    out, log, ttc = tmp_path / "ex.json", tmp_path / "ev.jsonl", tmp_path / "ttc.csv"
    code = main(["simulate", ipath, ppath, "-o", str(out), "--seed", "4", "--noise", "0.2",
                 "--delay", "A:A1:drill:60", "--stop", "B:2000:30", "--log", str(log), "--ttc", str(ttc)])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "planned TTC" in text and "final TTC" in text and "verified" in text
    ex = load_plan(out)
    assert ex.executed and json.loads(out.read_text())["executed"] is True
    hist = read_ttc_csv(ttc)
    assert hist[-1][1] == round(ex.ttc_s, 3)
    assert len(read_log(log).ticks) == len(hist)
    # the same command again refuses to overwrite, then --force replaces
    assert main(["simulate", ipath, ppath, "-o", str(out)]) == 5
    assert main(["simulate", ipath, ppath, "-o", str(out), "--force"]) == 0


def test_simulate_resume_from_the_command_line(tmp_path, crossing, capsys):
    ipath, ppath = _files(tmp_path, crossing)
    log = tmp_path / "ev.jsonl"
    assert main(["simulate", ipath, ppath, "-o", str(tmp_path / "a.json"), "--seed", "2", "--noise", "0.1",
                 "--log", str(log)]) == 0
    lines = log.read_bytes().split(b"\n")
    cut = tmp_path / "cut.jsonl"
    cut.write_bytes(b"\n".join(lines[:500]) + b"\n")
    assert main(["simulate", ipath, ppath, "-o", str(tmp_path / "b.json"), "--seed", "2", "--noise", "0.1",
                 "--resume", str(cut)]) == 0
    assert (tmp_path / "a.json").read_text() == (tmp_path / "b.json").read_text()
    assert main(["simulate", ipath, ppath, "-o", str(tmp_path / "c.json"), "--seed", "3", "--noise", "0.1",
                 "--resume", str(cut)]) == 2
    assert "settings.seed" in capsys.readouterr().err


def test_malformed_contingencies_exit_2(tmp_path, crossing, capsys):
    ipath, ppath = _files(tmp_path, crossing)
    for opt, val, why in [("--delay", "A:A1:dig:5", "KIND"), ("--stop", "A:10", "RIG:T:SECONDS"),
                          ("--breakdown", "Q:10", "unknown rig"), ("--delay", "A:A1:drill:x", "number")]:
        code = main(["simulate", ipath, ppath, "-o", str(tmp_path / "x.json"), opt, val])
        err = capsys.readouterr().err
        assert code == 2 and why in err and val in err
    assert not (tmp_path / "x.json").exists()


def test_a_stop_longer_than_the_tick_budget_exits_6_without_traceback(tmp_path, crossing, capsys):
    ipath, ppath = _files(tmp_path, crossing)
    ttc = load_plan(ppath).ttc_s
    code = main(["simulate", ipath, ppath, "-o", str(tmp_path / "ex.json"),
                 "--stop", f"A:10:{int(40 * ttc + 7200)}"])
    err = capsys.readouterr().err
    assert code == 6
    assert "simulation did not finish by t=" in err and "Traceback" not in err
    assert not (tmp_path / "ex.json").exists()
