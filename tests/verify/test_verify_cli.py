"""``dp3 verify INSTANCE PLAN``: exit codes 0 / 1 / 2 and what it prints."""
from __future__ import annotations

import json
from dataclasses import replace

import pytest

from dp3_cp.cli.main import main
from dp3_cp.instance import save_instance
from dp3_cp.plan import save_plan


@pytest.fixture()
def files(tmp_path, bench1, plan1):
    inst, plan = tmp_path / "bench.json", tmp_path / "plan.json"
    save_instance(bench1, inst)
    save_plan(plan1, plan)
    return inst, plan


def test_valid_plan_exits_0(files, capsys, plan1):
    inst, plan = files
    assert main(["verify", str(inst), str(plan)]) == 0
    out = capsys.readouterr().out.strip()
    assert out == f"valid: 3 holes, 1 rigs, TTC {plan1.ttc_s:.1f} s (plan)"


def test_violations_exit_1_one_line_each(files, capsys, plan1, tmp_path):
    inst, _ = files
    bad = tmp_path / "bad.json"
    save_plan(replace(plan1, ttc_s=plan1.ttc_s + 10.0), bad)
    assert main(["verify", str(inst), str(bad)]) == 1
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("ttc: ")
    assert lines[-1] == "invalid: 1 violation (1 listed)"


def test_file_round_trip_keeps_the_plan_valid(files, capsys):
    """The 6-decimal rounding of plan files does not break any tolerance."""
    inst, plan = files
    doc = json.loads(plan.read_text())
    assert doc["rigs"][0]["legs"][0]["path"][1][0] == round(doc["rigs"][0]["legs"][0]["path"][1][0], 6)
    assert main(["verify", str(inst), str(plan)]) == 0


def test_malformed_plan_exits_2_naming_the_key(files, capsys):
    inst, plan = files
    doc = json.loads(plan.read_text())
    doc["rigs"][0]["legs"][4]["path"][3][1] = "12,5"
    plan.write_text(json.dumps(doc))
    assert main(["verify", str(inst), str(plan)]) == 2
    err = capsys.readouterr().err
    assert "plan.json: rigs[0].legs[4].path[3][1]: expected a number" in err
    assert "Traceback" not in err


def test_not_json_exits_2(files, capsys, tmp_path):
    inst, _ = files
    junk = tmp_path / "junk.json"
    junk.write_text("{not json")
    assert main(["verify", str(inst), str(junk)]) == 2
    err = capsys.readouterr().err
    assert "junk.json" in err and "not valid JSON" in err and "Traceback" not in err


def test_missing_instance_file_exits_2(files, capsys, tmp_path):
    _, plan = files
    assert main(["verify", str(tmp_path / "nowhere.json"), str(plan)]) == 2
    assert "file not found" in capsys.readouterr().err
