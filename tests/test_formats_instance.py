"""Loading and validating rig models and instances (dp3-rig/1, dp3-instance/1)."""
from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from dp3_cp.errors import InputError, OutputExistsError
from dp3_cp.instance import (Instance, load_instance, load_rig_model, parse_instance, save_instance)
from dp3_cp.validate import read_json

ROOT = Path(__file__).resolve().parent.parent


def base_doc() -> dict:
    """A small valid instance document with an inline model."""
    model = read_json(ROOT / "models" / "pitviper-311.json")
    return {
        "format": "dp3-instance/1",
        "name": "t",
        "geofence": [[0, 0], [100, 0], [100, 60], [0, 60]],
        "targets": [{"id": "A", "x": 40.0, "y": 30.0, "depth": 12.0}, {"id": "B", "x": 56.0, "y": 30.0}],
        "rigs": [{"id": "R1", "model": "pv", "start": {"x": 20, "y": 10, "heading_deg": 0},
                  "park": {"x": 20, "y": 10, "heading_deg": 180}}],
        "models": {"pv": model},
        "settings": {"headings": 8, "heading_offset_deg": 0.0, "default_depth": 15.0},
        "rules": {"drill_last": ["B"], "forbid": {"R1": []}, "headings": {"A": [0, 180]}},
    }


def messages(doc: dict, name: str = "bench.json") -> list[str]:
    with pytest.raises(InputError) as exc:
        parse_instance(doc, name)
    return [str(p) for p in exc.value.problems]


def test_valid_document_loads_with_defaults():
    inst = parse_instance(base_doc(), "bench.json")
    assert isinstance(inst, Instance)
    assert [t.id for t in inst.targets] == ["A", "B"]
    assert inst.target("B").depth == 15.0  # settings.default_depth
    assert inst.settings.heading_grid_deg() == (0, 45, 90, 135, 180, 225, 270, 315)
    assert inst.allowed_headings_deg("A") == (0.0, 180.0)
    assert len(inst.allowed_headings_deg("B")) == 8
    m = inst.model_of("R1")
    assert m.drill_time(15.0) == pytest.approx(600.0)  # 15 m at 1.5 m/min
    assert inst.dwell_time("A", m) == pytest.approx(60 + 480 + 45)
    assert inst.rules.drill_last == ("B",)
    assert math.isclose(inst.rig("R1").park.heading, math.pi)


def test_every_bundled_model_loads_and_names_its_sources(models_dir):
    files = sorted(models_dir.glob("*.json"))
    assert {f.stem for f in files} >= {"pitviper-271", "pitviper-311", "pitviper-351"}
    for f in files:
        m = load_rig_model(f)
        assert m.name == f.stem
        assert "assumed" in m.source or "source" in m.source.lower() or "brochure" in m.source
        assert 0 < m.bit_to_front < m.length and m.reverse_speed <= m.max_speed


def test_not_json_names_file_and_line(tmp_path):
    p = tmp_path / "broken.json"
    p.write_text('{"format": "dp3-instance/1",\n "name": }')
    with pytest.raises(InputError) as exc:
        load_instance(p)
    assert str(exc.value) == f"{p}: not valid JSON (line 2, column 10: Expecting value)"


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        load_instance(tmp_path / "nope.json")


def test_mistyped_number_is_named_with_key_path():
    doc = base_doc()
    doc["targets"][1]["x"] = "12,5"
    assert messages(doc, "bench76.json") == ['bench76.json: targets[1].x: expected a number, got "12,5"']


def test_every_problem_is_reported_at_once():
    doc = base_doc()
    del doc["targets"][0]["y"]
    doc["targets"][1]["depth"] = -3
    doc["rigs"][0]["start"]["heading_deg"] = "north"
    del doc["geofence"]
    msgs = messages(doc)
    assert "bench.json: targets[0].y: missing required key" in msgs
    assert "bench.json: targets[1].depth: expected a number >= 0, got -3" in msgs
    assert 'bench.json: rigs[0].start.heading_deg: expected a number, got "north"' in msgs
    assert "bench.json: geofence: missing required key" in msgs


def test_wrong_format_tag():
    doc = base_doc()
    doc["format"] = "dp3-instance/2"
    assert messages(doc) == ['bench.json: format: expected "dp3-instance/1", got "dp3-instance/2"']


def test_duplicate_ids():
    doc = base_doc()
    doc["targets"][1]["id"] = "A"
    doc["rigs"].append(copy.deepcopy(doc["rigs"][0]))
    msgs = messages(doc)
    assert 'bench.json: targets[1].id: duplicate target id "A" (also targets[0])' in msgs
    assert 'bench.json: rigs[1].id: duplicate rig id "R1" (also rigs[0])' in msgs


def test_unknown_model_names_where_it_looked():
    doc = base_doc()
    doc["rigs"][0]["model"] = "pitviper-999"
    (msg,) = messages(doc)
    assert msg.startswith('bench.json: rigs[0].model: unknown model "pitviper-999": not in \'models\' and no pitviper-999.json in')


def test_model_resolved_from_models_folder(tmp_path):
    doc = base_doc()
    del doc["models"]
    doc["rigs"][0]["model"] = "pitviper-311"
    inst = parse_instance(doc, "bench.json")  # found in the repository's models/
    assert inst.model_of("R1").name == "pitviper-311"


def test_bad_inline_model_key_path():
    doc = base_doc()
    doc["models"]["pv"]["min_turn_radius"] = 0
    del doc["models"]["pv"]["drill_rate"]
    msgs = messages(doc)
    assert "bench.json: models.pv.min_turn_radius: expected a positive number, got 0" in msgs
    assert "bench.json: models.pv.drill_rate: missing required key" in msgs


@pytest.mark.parametrize("fence, expected", [
    ([[0, 0], [10, 0]], "geofence: expected a geofence polygon of at least 3 points, got 2"),
    ([[0, 0], [10, 10], [10, 0], [0, 10]], "geofence: expected a simple geofence polygon (no self-intersection)"),
    ([[0, 0], [10, 0], [0, 0], [0, 0]], "geofence: expected a geofence polygon of at least 3 points"),
    ("square", 'geofence: expected a list, got "square"'),
])
def test_geofence_problems(fence, expected):
    doc = base_doc()
    doc["geofence"] = fence
    (msg,) = messages(doc)
    assert expected in msg


def test_closed_ring_is_accepted():
    doc = base_doc()
    doc["geofence"] = doc["geofence"] + [doc["geofence"][0]]
    assert len(parse_instance(doc, "b.json").geofence) == 4


def test_negative_depth():
    doc = base_doc()
    doc["targets"][0]["depth"] = -1
    assert messages(doc) == ["bench.json: targets[0].depth: expected a number >= 0, got -1"]


def test_rules_naming_unknown_holes_and_rigs_and_off_grid_headings():
    doc = base_doc()
    doc["rules"] = {"drill_last": ["Z9"], "forbid": {"R7": ["A"], "R1": ["Q"]}, "headings": {"A": [10], "Y": [0]}}
    msgs = messages(doc)
    assert 'bench.json: rules.drill_last[0]: unknown target "Z9"' in msgs
    assert 'bench.json: rules.forbid.R7: unknown rig "R7"' in msgs
    assert 'bench.json: rules.forbid.R1[0]: unknown target "Q"' in msgs
    assert "bench.json: rules.headings.A[0]: expected a heading on the grid (0, 45, 90, 135, 180, 225, 270, 315), got 10" in msgs
    assert 'bench.json: rules.headings.Y: unknown target "Y"' in msgs


def test_heading_grid_with_offset():
    doc = base_doc()
    doc["settings"] = {"headings": 4, "heading_offset_deg": 30.0}
    doc["rules"]["headings"] = {"A": [120, 300]}
    inst = parse_instance(doc, "b.json")
    assert inst.settings.heading_grid_deg() == (30.0, 120.0, 210.0, 300.0)
    assert inst.allowed_headings_deg("A") == (120.0, 300.0)


def test_top_level_not_an_object():
    assert messages([1, 2], "x.json") == ["x.json: (top level): expected an object, got a list of 2"]


def test_save_and_load_round_trip(tmp_path):
    inst = parse_instance(base_doc(), "b.json")
    out = tmp_path / "copy.json"
    save_instance(inst, out)
    back = load_instance(out)
    assert back.targets == inst.targets and back.rigs == inst.rigs
    assert dict(back.models) == dict(inst.models)
    assert back.rules.to_json() == inst.rules.to_json()
    with pytest.raises(OutputExistsError):
        save_instance(inst, out)
    save_instance(inst, out, overwrite=True)
    assert json.loads(out.read_text())["name"] == "t"


def test_invalid_inline_model_is_not_also_reported_unknown():
    doc = base_doc()
    doc["models"]["pv"]["width"] = "wide"
    assert messages(doc) == ['bench.json: models.pv.width: expected a number, got "wide"']
