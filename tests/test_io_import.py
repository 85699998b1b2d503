"""Assembling instances from drill plans: validation through parse_instance, errors in the right file,
local origins, the axis-order hint, round trips through IREDES and CSV, and dp3 check on the results."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from dp3_cp.check import check_instance
from dp3_cp.errors import InputError
from dp3_cp.instance import load_instance
from dp3_cp.io import (build_instance, holes_outside, import_collars, import_iredes, instance_holes, parse_fleet,
                       parse_origin, read_iredes, read_site, site_geojson, write_collars, write_iredes)

DATA = Path(__file__).resolve().parent / "data" / "io"
ROOT = Path(__file__).resolve().parent.parent
REAL = ROOT / "instances" / "real"


def messages(exc: pytest.ExceptionInfo) -> list[str]:
    return [str(p) for p in exc.value.problems]


def test_imported_instance_validates_embeds_models_and_passes_check():
    inst = import_iredes(DATA / "plan_ns.xml", DATA / "fence.geojson", DATA / "fleet.json")
    assert inst.name == "plan_ns"
    assert [t.id for t in inst.targets] == ["H1", "H2", "H3", "H4"]
    assert [r.id for r in inst.rigs] == ["R1", "R2"]
    assert inst.models["pitviper-311"].length == pytest.approx(14.2)  # found in models/, embedded
    assert inst.obstacles == (((100, 10), (108, 10), (108, 18), (100, 18)),)
    assert "plan_ns.xml (IREDES, axis order ne)" in inst.description
    assert check_instance(inst) == []
    assert "models" in inst.to_json()


def test_fleet_problems_are_reported_against_the_fleet_file_with_key_paths():
    with pytest.raises(InputError) as exc:
        import_iredes(DATA / "plan_ns.xml", DATA / "fence.geojson", DATA / "fleet_bad.json")
    msgs = messages(exc)
    assert "fleet_bad.json: models.small.length: expected a positive number, got -4" in msgs
    assert 'fleet_bad.json: rigs[0].start.x: expected a number, got "a"' in msgs
    assert "fleet_bad.json: rigs[1].park: missing required key" in msgs
    assert any(m.startswith('fleet_bad.json: rigs[1].model: unknown model "no-such-rig"') for m in msgs)


@pytest.mark.parametrize("doc, expected", [
    ({"models": {}}, "f.json: rigs: missing required key"),
    ({"rigs": []}, "f.json: rigs: expected at least one rig"),
    ({"rigs": {}}, "f.json: rigs: expected a list, got an object"),
    ({"rigs": [{}], "models": []}, "f.json: models: expected an object, got a list of 0"),
    ("rigs", 'f.json: (top level): expected an object, got "rigs"'),
])
def test_fleet_file_shape(doc, expected):
    with pytest.raises(InputError) as exc:
        parse_fleet(doc, "f.json")
    assert messages(exc) == [expected]


def test_problems_of_holes_and_site_go_to_their_files():
    holes = read_iredes(DATA / "plan_ns.xml")
    site = read_site(DATA / "fence.geojson")
    fleet = parse_fleet({"rigs": [{"id": "R1", "model": "pitviper-311",
                                   "start": {"x": 20, "y": 95, "heading_deg": 270},
                                   "park": {"x": 20, "y": 95, "heading_deg": 270}}]}, "fl.json", str(DATA / "f.json"))
    from dataclasses import replace
    bad = [replace(holes[0], depth=float("nan"))] + holes[1:]
    with pytest.raises(InputError) as exc:
        build_instance(bad, "plan_ns.xml", site, fleet, name="x")
    assert messages(exc) == ["plan_ns.xml: DrillPlan/Hole[1]: depth: expected a number, got nan"]


def test_origin_auto_shifts_everything_and_is_recorded():
    inst = import_iredes(REAL / "p7_b12.xml", REAL / "p7_b12_fence.geojson", REAL / "fleet.json", origin="auto")
    assert "x = easting - 512300, y = northing - 7012400" in inst.description
    assert "kept as the instance's origin" in inst.description and inst.origin == (512300.0, 7012400.0)
    t = inst.target("12-001")
    assert (t.x, t.y) == (50.0, 20.0)
    assert (inst.rig("R1").start.x, inst.rig("R1").start.y) == (138.2, 26.0)
    assert min(x for x, _ in inst.geofence) == 34.0 and min(y for _, y in inst.geofence) == 3.0
    assert check_instance(inst) == []
    raw = import_iredes(REAL / "p7_b12.xml", REAL / "p7_b12_fence.geojson", REAL / "fleet.json")
    assert (raw.target("12-001").x, raw.target("12-001").y) == (512350.0, 7012420.0)


def test_parse_origin():
    assert parse_origin("auto") == "auto" and parse_origin(" None ") == "none"
    assert parse_origin("512300, 7012400.5") == (512300.0, 7012400.5)
    with pytest.raises(InputError, match="expected auto, none or X,Y"):
        parse_origin("12")


def test_wrong_axis_order_gets_a_hint():
    with pytest.raises(InputError) as exc:
        import_iredes(REAL / "p7_b12.xml", REAL / "p7_b12_fence.geojson", REAL / "fleet.json", axis_order="en")
    (msg,) = messages(exc)
    assert msg.startswith("p7_b12.xml: 20 of 20 holes lie outside the geofence")
    assert msg.endswith("pass --axis-order ne")


def test_real_example_iredes_and_csv_give_the_same_bench():
    a = import_iredes(REAL / "p7_b12.xml", REAL / "p7_b12_fence.geojson", REAL / "fleet.json", origin="auto")
    b = import_collars(REAL / "p7_b12_collars.csv", REAL / "p7_b12_fence.geojson", REAL / "fleet.json",
                       origin="auto")
    assert len(a.targets) == 20
    assert [(t.id, t.x, t.y) for t in a.targets] == [(t.id, t.x, t.y) for t in b.targets]
    assert [t.depth for t in a.targets] == pytest.approx([t.depth for t in b.targets], abs=1e-6)
    assert len(a.obstacles) == 1 and holes_outside(a) == []
    assert sum(REAL.joinpath(f).stat().st_size for f in ("p7_b12.xml", "p7_b12_collars.csv",
                                                          "p7_b12_fence.geojson", "fleet.json")) < 16_000


def test_holes_outside_lists_them():
    inst = import_iredes(DATA / "plan_ns.xml", DATA / "fence.geojson", DATA / "fleet.json")
    from dataclasses import replace
    moved = replace(inst, targets=inst.targets[:3] + (replace(inst.targets[3], x=500.0),))
    assert holes_outside(moved) == ["H4"]


def _same_holes(a, b):
    assert [t.id for t in a.targets] == [t.id for t in b.targets]
    for s, t in zip(a.targets, b.targets):
        assert abs(s.x - t.x) <= 1e-6 and abs(s.y - t.y) <= 1e-6 and abs(s.depth - t.depth) <= 1e-6


@pytest.mark.parametrize("axis_order", ["ne", "en"])
def test_bundled_bench_round_trips_through_iredes(tmp_path, axis_order):
    src = ROOT / "instances" / "bench27.json"
    inst = load_instance(src)
    write_iredes(instance_holes(inst), tmp_path / "b.xml", axis_order=axis_order, elevation=1200.0)
    (tmp_path / "site.geojson").write_text(json.dumps(site_geojson(inst.geofence, inst.obstacles)))
    back = import_iredes(tmp_path / "b.xml", tmp_path / "site.geojson", src, axis_order=axis_order, name=inst.name)
    _same_holes(inst, back)
    assert back.rigs == inst.rigs
    assert check_instance(back) == []


def test_bundled_bench_round_trips_through_csv_with_a_mine_origin(tmp_path):
    src = ROOT / "instances" / "bench27.json"
    inst = load_instance(src)
    origin = (512300.0, 7012400.0)
    write_collars(instance_holes(inst, origin), tmp_path / "b.csv", elevation=900.0)
    fence = tuple((x + origin[0], y + origin[1]) for x, y in inst.geofence)
    (tmp_path / "site.geojson").write_text(json.dumps(site_geojson(fence)))
    doc = json.loads(src.read_text())
    for rig in doc["rigs"]:
        for key in ("start", "park"):
            rig[key]["x"] += origin[0]
            rig[key]["y"] += origin[1]
    (tmp_path / "fleet.json").write_text(json.dumps({"rigs": doc["rigs"], "models": doc.get("models", {})}))
    back = import_collars(tmp_path / "b.csv", tmp_path / "site.geojson", tmp_path / "fleet.json",
                          origin=origin, name=inst.name)
    _same_holes(inst, back)
    for r, s in zip(inst.rigs, back.rigs):
        assert abs(r.start.x - s.start.x) < 1e-6 and abs(r.park.y - s.park.y) < 1e-6
    assert check_instance(back) == []
