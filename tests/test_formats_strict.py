"""Strict inputs (issue 16): unknown keys and missing keys are errors naming the file, the key path and
the nearest valid key; a plan for another bench gets one error and exit 2 from every command taking a plan."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from dp3_cp.cli.main import main
from dp3_cp.plan import Activity, Plan, RigPlan, save_plan
from dp3_cp.validate import read_json

ROOT = Path(__file__).resolve().parent.parent
TINY = ROOT / "instances" / "tiny4.json"


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def write(tmp_path: Path, name: str, doc: dict) -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize("edit, expected", [
    (lambda d: d["targets"][3].__setitem__("dpeth", 40),
     'bench.json: targets[3].dpeth: unknown key; did you mean "depth"?'),
    (lambda d: d.setdefault("settings", {}).__setitem__("headngs", 4),
     'bench.json: settings.headngs: unknown key; did you mean "headings"?'),
    (lambda d: d["rigs"][0]["start"].__setitem__("heading", 90),
     'bench.json: rigs[0].start.heading: unknown key; did you mean "heading_deg"?'),
    (lambda d: d.__setitem__("geofnce", d["geofence"]),
     'bench.json: geofnce: unknown key; did you mean "geofence"?'),
    (lambda d: next(iter(d["models"].values())).__setitem__("drill_rat", 1.0),
     'unknown key; did you mean "drill_rate"?'),
    (lambda d: d["targets"][0].pop("x"), "bench.json: targets[0].x: missing required key"),
    (lambda d: d["rigs"][0].pop("park"), "bench.json: rigs[0].park: missing required key"),
])
def test_instance_unknown_or_missing_key_exits_2(capsys, tmp_path, edit, expected):
    doc = read_json(TINY)
    doc.setdefault("models", {"pitviper-311": read_json(ROOT / "models" / "pitviper-311.json")})
    for r in doc["rigs"]:
        r["model"] = next(iter(doc["models"]))
    edit(doc)
    code, _, err = run(capsys, "check", write(tmp_path, "bench.json", doc))
    assert code == 2
    assert any(expected in line for line in err.splitlines()), err


def test_rig_model_file_unknown_key_names_the_model_file(capsys, tmp_path):
    model = read_json(ROOT / "models" / "pitviper-311.json")
    model["min_turn_radus"] = model.pop("min_turn_radius")
    (tmp_path / "models").mkdir()
    write(tmp_path / "models", "pitviper-311.json", model)
    doc = read_json(TINY)
    doc.pop("models", None)
    for r in doc["rigs"]:
        r["model"] = "pitviper-311"
    code, _, err = run(capsys, "check", write(tmp_path, "bench.json", doc))
    assert code == 2
    assert 'pitviper-311.json: min_turn_radus: unknown key; did you mean "min_turn_radius"?' in err
    assert "pitviper-311.json: min_turn_radius: missing required key" in err


def test_plan_unknown_key_exits_2(capsys, tmp_path):
    plan = tmp_path / "plan.json"
    save_plan(Plan("tiny4", 10.0, (RigPlan("R1", (Activity("drill", "T1", 0.0, 1.0),)),)), plan)
    doc = json.loads(plan.read_text())
    doc["rigs"][0]["legs"][0]["t_stat"] = doc["rigs"][0]["legs"][0].pop("t_start")
    plan.write_text(json.dumps(doc))
    code, _, err = run(capsys, "verify", TINY, plan)
    assert code == 2
    assert 'plan.json: rigs[0].legs[0].t_stat: unknown key; did you mean "t_start"?' in err
    assert "plan.json: rigs[0].legs[0].t_start: missing required key" in err


@pytest.fixture
def other_plan(tmp_path) -> Path:
    """A plan for another bench (bench27's name, rigs and holes), checked before anything else happens."""
    p = tmp_path / "other.json"
    save_plan(Plan("bench27", 100.0, (RigPlan("R9", (Activity("drill", "X1", 0.0, 1.0),
                                                     Activity("drill", "X2", 1.0, 2.0))),)), p)
    return p


@pytest.mark.parametrize("argv", [
    ["verify", "{inst}", "{plan}"],
    ["simulate", "{inst}", "{plan}", "-o", "{tmp}/ex.json"],
    ["export", "{inst}", "{plan}", "--schedule", "{tmp}/s.csv"],
    ["plot", "{inst}", "{plan}", "-o", "{tmp}/p.png"],
    ["bench", "delays", "{inst}", "{plan}"],
    ["bench", "stn", "--plan", "{plan}", "{inst}"],
])
def test_plan_for_another_bench_is_one_error_exit_2(capsys, tmp_path, other_plan, argv):
    args = [a.format(inst=TINY, plan=other_plan, tmp=tmp_path) for a in argv]
    code, out, err = run(capsys, *args)
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines == [f"error: {other_plan}: the plan is for bench 'bench27', not 'tiny4': 2 of its holes (X1, X2) "
                     f"are not in the instance; its rigs R9 are not in the instance; give the plan made for this "
                     f"instance"], err
    assert not list(tmp_path.glob("ex.json")) and not list(tmp_path.glob("*.csv")) and not list(tmp_path.glob("*.png"))
