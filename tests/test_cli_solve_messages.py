"""What ``dp3 solve`` says when there is no plan: the reasons of an infeasible bench once, and for
no plan within the time limit (exit 4) the solver's reasons with what to try."""
from __future__ import annotations

import json

from dp3_cp.cli import solve as cli_solve
from dp3_cp.cli.main import main
from dp3_cp.result import NO_PLAN, Result


def test_infeasible_reasons_are_printed_once(tmp_path, capsys, instances_dir):
    doc = json.loads((instances_dir / "tiny4.json").read_text())
    doc["targets"][0]["x"] = -500.0
    bad = tmp_path / "out.json"
    bad.write_text(json.dumps(doc))
    assert main(["solve", str(bad), "--time-limit", "10", "-q"]) == 3
    cap = capsys.readouterr()
    reason = "lies outside the geofence [hole_outside_geofence]"
    assert (cap.out + cap.err).count(reason) == 1
    assert "status      INFEASIBLE" in cap.out


def test_no_plan_says_why_and_what_to_try(monkeypatch, capsys, instances_dir):
    def solver(instance, **kw):
        return Result("cp-sat", NO_PLAN, None, None, 1480.4, 30.2, diagnosis=[
            "rigs R1 and R2 could not be coordinated around T003 within the time limit"],
            stats={"tables_s": 25.0})

    monkeypatch.setitem(cli_solve.SOLVERS, "cp", solver)
    path = str(instances_dir / "tiny4.json")
    assert main(["solve", path, "--time-limit", "30", "-q"]) == 4
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "No plan that passes every rule was found for tiny4 within 30 s."
    assert err[1:3] == ["Why:", "  rigs R1 and R2 could not be coordinated around T003 within the time limit"]
    assert "What to try:" in err
    text = "\n".join(err)
    assert "--time-limit 120" in text and "motion tables took 25 s of the 30 s; --cache-dir DIR" in text
    assert f"check the holes named above (T003): dp3 path {path} --from T003:0 --fan" in text
    assert "the rigs named above (R1, R2)" in text
    assert f"dp3 check {path}" in text


def test_no_plan_reasons_are_not_repeated_in_the_summary(monkeypatch, capsys, instances_dir):
    reason = "time limit of 30 s reached (3/4 holes sequenced, 2 with a heading)"
    monkeypatch.setitem(cli_solve.SOLVERS, "cp", lambda instance, **kw: Result(
        "search", NO_PLAN, None, None, None, 30.0, diagnosis=[reason]))
    assert main(["solve", str(instances_dir / "tiny4.json"), "--time-limit", "30", "-q"]) == 4
    cap = capsys.readouterr()
    assert reason not in cap.out and cap.err.count(reason) == 1
