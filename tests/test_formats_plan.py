"""Loading, validating and saving plans (dp3-plan/1)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dp3_cp.errors import InputError, OutputExistsError
from dp3_cp.plan import Activity, Move, Plan, RigPlan, computed_ttc, load_plan, parse_plan, save_plan


def small_plan() -> Plan:
    path = np.array([[0.0, 0.0, 0.0, math.pi / 2, 1], [0.5, 0.0, 0.4, math.pi / 2, 1]])
    back = np.array([[200.0, 0.0, 0.4, math.pi / 2, -1], [201.0, 0.0, 0.0, math.pi / 2, -1]])
    legs = (Move("start", "T1", path), Activity("level", "T1", 0.5, 60.5),
            Activity("drill", "T1", 60.5, 150.0), Activity("delevel", "T1", 150.0, 195.0),
            Move("T1", "park", back))
    return Plan("b", 201.0, (RigPlan("R1", legs),), {"name": "hand", "lower_bound_s": 100.0})


def test_round_trip(tmp_path):
    plan = small_plan()
    f = tmp_path / "plan.json"
    save_plan(plan, f)
    back = load_plan(f)
    assert back.instance == "b" and back.ttc_s == 201.0 and back.solver["lower_bound_s"] == 100.0
    (rig,) = back.rigs
    assert [leg.kind for leg in rig.legs] == ["move", "level", "drill", "delevel", "move"]
    np.testing.assert_allclose(rig.legs[0].path, plan.rigs[0].legs[0].path, atol=1e-6)
    assert rig.drilled() == ["T1"] and computed_ttc(back.rigs) == 201.0
    assert json.loads(f.read_text())["rigs"][0]["legs"][0]["path"][0] == [0.0, 0.0, 0.0, 90.0, 1]
    with pytest.raises(OutputExistsError):
        save_plan(plan, f)


def test_executed_flag_and_removed_rig_round_trip():
    doc = small_plan().to_json()
    doc["executed"] = True
    doc["rigs"][0]["removed_at_s"] = 195.0
    plan = parse_plan(doc, "p.json")
    assert plan.executed and plan.rigs[0].removed_at_s == 195.0
    assert parse_plan(plan.to_json(), "p.json").rigs[0].removed_at_s == 195.0


def errors(doc) -> list[str]:
    with pytest.raises(InputError) as exc:
        parse_plan(doc, "p.json")
    return [str(p) for p in exc.value.problems]


def test_bad_gear_and_sample_shape():
    doc = small_plan().to_json()
    doc["rigs"][0]["legs"][0]["path"][1][4] = 0
    doc["rigs"][0]["legs"][4]["path"][0] = [1, 2, 3]
    msgs = errors(doc)
    assert "p.json: rigs[0].legs[0].path[1][4]: expected gear 1 or -1, got 0" in msgs
    assert "p.json: rigs[0].legs[4].path[0]: expected [t, x, y, heading_deg, gear], got a list of 3" in msgs


def test_unknown_kind_and_missing_keys():
    doc = small_plan().to_json()
    doc["rigs"][0]["legs"][1]["kind"] = "tram"
    del doc["rigs"][0]["legs"][2]["t_end"]
    del doc["ttc_s"]
    msgs = errors(doc)
    assert 'p.json: rigs[0].legs[1].kind: expected one of move, level, drill, delevel, got "tram"' in msgs
    assert "p.json: rigs[0].legs[2].t_end: missing required key" in msgs
    assert "p.json: ttc_s: missing required key" in msgs


def test_empty_path_and_duplicate_rig():
    doc = small_plan().to_json()
    doc["rigs"][0]["legs"][0]["path"] = []
    doc["rigs"].append(doc["rigs"][0])
    msgs = errors(doc)
    assert "p.json: rigs[0].legs[0].path: expected at least one sample" in msgs
    assert 'p.json: rigs[1].id: duplicate rig id "R1"' in msgs


def test_computed_ttc_ignores_removed_rigs():
    plan = small_plan()
    removed = RigPlan("R2", plan.rigs[0].legs[:3], removed_at_s=150.0)
    late = RigPlan("R3", (Activity("level", "T9", 0.0, 500.0),), removed_at_s=500.0)
    assert computed_ttc(plan.rigs + (removed, late)) == 201.0
    assert computed_ttc(()) == 0.0
