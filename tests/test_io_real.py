"""Real drill plans end to end (issue 13): the files mines export, as they come.

Fixtures in tests/data/io/real_* (made by make_fixtures.py there): one 24-hole pattern (rows at compass
bearing 147 deg, 140 / 165 mm, the last row inclined, two holes drilled) as Kirra's headerless 4/7/9/12/14
column CSVs, a Kirra-headed and a Surpac CSV, a Surface Manager style IREDES DRPPlan, and its boundary as
DXF and Surpac string files.
"""
from __future__ import annotations

import json
import math
import re
import zlib
from pathlib import Path

import numpy as np
import pytest

from dp3_cp.cli.main import main
from dp3_cp.instance import load_instance, load_rig_model
from dp3_cp.io import checksum_ok, iredes_checksum, read_collars, read_iredes
from dp3_cp.io.pattern import compass, row_direction, sub_patterns
from dp3_cp.io.synthetic import pattern_holes
from dp3_cp.plan import Activity, Plan, RigPlan, save_plan

DATA = Path(__file__).resolve().parent / "data" / "io"
ROOT = Path(__file__).resolve().parent.parent
FLEET = DATA / "real_fleet.json"


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def imp(capsys, kind: str, src: Path, out: Path, *extra) -> tuple[int, str, str]:
    return run(capsys, "import", kind, src, "--fleet", FLEET, "-o", out, *extra)


@pytest.fixture(scope="module")
def reference():
    """The pattern as the IREDES file has it (collars, depths, dips)."""
    return {h.id: h for h in read_iredes(DATA / "real_sm.xml")}


@pytest.mark.parametrize("n", [4, 7, 9, 12, 14])
def test_kirra_headerless_layouts(reference, n):
    notes: list[str] = []
    holes = read_collars(DATA / f"real_kirra_{n}col.csv", notes=notes)
    assert notes == [f"real_kirra_{n}col.csv: no header: Kirra's {n}-column layout"]
    assert [h.id for h in holes] == list(reference)
    for h in holes:
        ref = reference[h.id]
        assert (h.x, h.y, h.z) == (ref.x, ref.y, ref.z)  # double precision, unchanged
        if n == 4:
            assert h.depth is None
        else:
            assert math.isclose(h.depth, ref.depth, abs_tol=1e-6)
            assert math.isclose(h.dip_deg, ref.dip_deg, abs_tol=1e-6)
        if n >= 9:
            assert h.diameter_mm in (140.0, 165.0) and h.type == "Production"
    inclined = holes[-1]
    if n > 4:
        assert math.isclose(inclined.dip_deg, 75.0, abs_tol=1e-6) and math.isclose(inclined.bearing_deg, 237.0)


def test_headed_csvs_need_no_column_map(reference):
    kirra = read_collars(DATA / "real_kirra_headed.csv")
    surpac = read_collars(DATA / "real_surpac.csv")
    for holes in (kirra, surpac):
        assert [h.id for h in holes] == list(reference)
        for h in holes:
            ref = reference[h.id]
            assert (h.x, h.y, h.z) == (ref.x, ref.y, ref.z)
            assert math.isclose(h.depth, ref.depth, abs_tol=1e-6) and h.diameter_mm == ref.diameter_mm
            assert math.isclose(h.dip_deg, ref.dip_deg, abs_tol=1e-6)
    assert [h.id for h in kirra if h.drilled] == ["PA4", "PB6"]
    assert math.isclose(surpac[-1].bearing_deg, 237.0)


def test_columns_by_number_for_other_headerless_files():
    text = "x,PX1,100.5,200.25,1240,12\nx,PX2,103.5,200.25,1240,11\n"
    with pytest.raises(Exception, match="no header and 6 columns"):
        from dp3_cp.io import parse_collars
        parse_collars(text, "six.csv")
    from dp3_cp.io import parse_collars, parse_column_map
    cols = parse_column_map("HoleID=2,Easting=3,Northing=4,Elevation=5,Depth=6")
    holes = parse_collars(text, "six.csv", columns=cols)
    assert [(h.id, h.x, h.y, h.z, h.depth) for h in holes] == [("PX1", 100.5, 200.25, 1240.0, 12.0),
                                                                ("PX2", 103.5, 200.25, 1240.0, 11.0)]
    # the 14-column layout: a column given by number overrides Kirra's layout, the rest stays
    holes = read_collars(DATA / "real_kirra_14col.csv", columns={"HoleID": "3", "Depth": "10"})
    assert holes[0].id == "PA1" and holes[0].depth == 140.0  # (the diameter column, as asked)
    with pytest.raises(Exception, match='line 2: duplicate hole id "P12"'):  # column 1 is the blast name
        read_collars(DATA / "real_kirra_14col.csv", columns={"HoleID": "1"})


def test_iredes_surface_manager_structure_and_checksum(reference):
    text = (DATA / "real_sm.xml").read_bytes().decode("utf-8")
    assert checksum_ok(text) is True and "\r\n" in text
    # Kirra's algorithm, written out independently: table-driven CRC-32 without the final inversion
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (0xEDB88320 ^ (c >> 1)) if c & 1 else c >> 1
        table.append(c)
    crc = 0xFFFFFFFF
    zeroed = text.replace(text[text.index("<IR:ChkSum>"):text.index("</IR:ChkSum>")], "<IR:ChkSum>0")
    for ch in zeroed:
        crc = (crc >> 8) ^ table[(crc ^ ord(ch)) & 0xFF]
    assert f"<IR:ChkSum>{crc}</IR:ChkSum>" in text and crc == iredes_checksum(zeroed)
    assert crc != zlib.crc32(zeroed.encode())  # not the plain CRC-32
    assert checksum_ok(text.replace("<HoleId>PA1<", "<HoleId>PA9<")) is False
    assert reference["PA4"].drilled and reference["PA1"].diameter_mm in (140.0, 165.0)


def test_import_iredes_with_dxf_boundary_leaves_out_drilled_holes(capsys, tmp_path):
    out = tmp_path / "p.json"
    code, stdout, _ = imp(capsys, "iredes", DATA / "real_sm.xml", out, "--geofence", DATA / "real_boundary.dxf",
                          "--origin", "auto")
    assert code == 0
    assert "left out 2 holes marked drilled in real_sm.xml: PA4, PB6" in stdout
    assert "real_sm.xml: IREDES checksum ok" in stdout
    assert "geofence LWPOLYLINE" in stdout and "(layer TOE) (open)" in stdout
    inst = load_instance(out)
    assert len(inst.targets) == 22 and len(inst.obstacles) == 1 and inst.origin == (511900.0, 7011900.0)
    t = inst.targets[-1]
    assert t.dip_deg == pytest.approx(75.0) and t.bearing_deg == pytest.approx(237.0) and t.elevation is not None
    assert run(capsys, "check", out)[0] == 0


def test_surpac_string_boundary_and_one_that_leaves_holes_out(capsys, tmp_path):
    code, _, _ = imp(capsys, "csv", DATA / "real_surpac.csv", tmp_path / "s.json", "--geofence",
                     DATA / "real_boundary.str")
    assert code == 0 and len(load_instance(tmp_path / "s.json").obstacles) == 1
    code, _, err = imp(capsys, "csv", DATA / "real_surpac.csv", tmp_path / "t.json", "--geofence",
                       DATA / "real_boundary_small.str")
    assert code == 2 and not (tmp_path / "t.json").exists()
    assert "error: real_boundary_small.str: string 1 (lines 3-7): the geofence does not contain" in err
    assert "PA1" in err and "--geofence auto" in err


def test_geofence_auto_is_stated_and_contains_holes_and_rigs(capsys, tmp_path):
    out = tmp_path / "a.json"
    code, stdout, _ = imp(capsys, "csv", DATA / "real_kirra_14col.csv", out, "--geofence", "auto")
    margin = math.ceil(math.hypot(12.0 - 0.6, 1.5) + 6.0)  # smartroc-d65: farthest corner + turning radius
    assert code == 0 and f"buffered by {margin} m (derived from the rig models" in stdout
    inst = load_instance(out)
    assert "Geofence auto" in inst.description and run(capsys, "check", out)[0] == 0
    code, stdout, _ = imp(capsys, "csv", DATA / "real_kirra_14col.csv", out, "--geofence", "auto",
                          "--fence-margin", "30", "--fence-hull", "convex", "--force")
    assert code == 0 and "convex hull" in stdout and "buffered by 30 m (--fence-margin)" in stdout


def test_heading_offset_follows_the_rows_or_the_option(capsys, tmp_path):
    out = tmp_path / "h.json"
    code, stdout, _ = imp(capsys, "csv", DATA / "real_kirra_7col.csv", out, "--geofence", "auto")
    offset = load_instance(out).settings.heading_offset_deg
    assert code == 0 and "rows run at bearing 147" in stdout
    assert abs(offset - (90.0 - 147.0) % 45.0) < 1.0  # rows at compass 147 = 303 deg CCW from east
    code, stdout, _ = imp(capsys, "csv", DATA / "real_kirra_7col.csv", out, "--geofence", "auto", "--force",
                          "--heading-offset", "10")
    assert code == 0 and load_instance(out).settings.heading_offset_deg == 10.0


def test_row_direction_and_sub_patterns():
    a = pattern_holes(120, spacing=6.0, burden=5.2, bearing=147.0, seed=1)
    b = pattern_holes(100, spacing=6.0, burden=5.2, bearing=100.0, seed=2, origin=(512400.0, 7012000.0))
    assert abs(compass(row_direction([(h.x, h.y) for h in a])[0]) - 147.0) <= 0.5
    subs = sub_patterns([(h.x, h.y) for h in a + b])
    assert [len(s.holes) for s in subs] == [120, 100]
    assert [compass(s.direction_deg) for s in subs] == pytest.approx([147, 100], abs=1.0)
    rng = np.random.default_rng(0)
    assert row_direction(rng.uniform(0, 60, (80, 2)))[1] < 0.3  # scattered holes: no clear rows


def test_sub_patterns_are_reported_on_import(capsys, tmp_path):
    a = pattern_holes(40, spacing=3.6, burden=3.0, bearing=147.0, seed=1, prefix="A")
    b = pattern_holes(30, spacing=3.6, burden=3.0, bearing=100.0, seed=2, origin=(512100.0, 7012000.0), prefix="B")
    csv = tmp_path / "two.csv"
    csv.write_text("Hole ID,Easting,Northing,Elevation,Length\n" +
                   "".join(f"{h.id},{h.x},{h.y},{h.z},{h.depth}\n" for h in a + b))
    fleet = tmp_path / "fleet.json"
    fleet.write_text(json.dumps({"rigs": [{"id": "R1", "model": "smartroc-t45",
                                           "start": {"x": a[0].x - 10, "y": a[0].y, "heading_deg": 0},
                                           "park": {"x": a[0].x - 10, "y": a[0].y, "heading_deg": 0}}]}))
    code, stdout, _ = run(capsys, "import", "csv", csv, "--fleet", fleet, "--geofence", "auto", "-o", tmp_path / "i.json")
    found = re.search(r"2 sub-patterns with different row bearings: 40 holes \(AA1, \.\.\.\) rows at bearing "
                      r"([\d.]+) deg; 30 holes \(BA1, \.\.\.\) rows at bearing ([\d.]+) deg", stdout)
    assert code == 0 and found, stdout
    assert [float(found.group(1)), float(found.group(2))] == pytest.approx([147, 100], abs=1.0)


@pytest.mark.parametrize("text, expected", [
    ("Hole,X,Y,Z,Length\nA1,1,2,3,10\nA2,4,5,6,10\nA1,7,8,9,10\n", 'line 4: duplicate hole id "A1" (also line 2)'),
    ("Hole,X,Y,Z,Length\nA1,1,,3,10\nA2,4,5,6,10\n", 'line 2, column "Y": expected a number, got an empty cell'),
    ("Hole,Z,Length\nA1,3,10\n", "line 1: missing column Easting"),
])
def test_bad_collar_files_exit_2(capsys, tmp_path, text, expected):
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    code, _, err = imp(capsys, "csv", csv, tmp_path / "b.json", "--geofence", "auto")
    assert code == 2 and f"error: bad.csv: {expected}" in err and not (tmp_path / "b.json").exists()


def test_duplicate_hole_ids_in_iredes_exit_2(capsys, tmp_path):
    text = (DATA / "real_sm.xml").read_text().replace("<HoleId>PA2<", "<HoleId>PA1<")
    bad = tmp_path / "dup.xml"
    bad.write_text(text)
    code, _, err = imp(capsys, "iredes", bad, tmp_path / "d.json", "--geofence", "auto")
    assert code == 2 and 'DrillPlan/Hole[2]/HoleId: duplicate hole id "PA1" (also DrillPlan/Hole[1])' in err


def test_drill_rate_per_diameter_sets_the_drill_time(capsys, tmp_path):
    out = tmp_path / "r.json"
    assert imp(capsys, "iredes", DATA / "real_sm.xml", out, "--geofence", "auto")[0] == 0
    inst = load_instance(out)
    model = load_rig_model(ROOT / "models" / "smartroc-d65.json")
    by_dia = {t.diameter_mm: t for t in inst.targets}
    for dia, rate in ((140.0, 0.8), (165.0, 0.65)):
        t = by_dia[dia]
        assert inst.drill_time(t.id, inst.models["smartroc-d65"]) == pytest.approx(t.depth / rate * 60.0)
    assert model.rate_for(152.5) == pytest.approx(0.725) and model.rate_for(None) == model.drill_rate


def test_export_restores_the_mine_grid_and_writes_iredes_per_rig(capsys, tmp_path, reference):
    inst_file = tmp_path / "e.json"
    assert imp(capsys, "iredes", DATA / "real_sm.xml", inst_file, "--geofence", "auto", "--origin", "auto")[0] == 0
    inst = load_instance(inst_file)
    ids = [t.id for t in inst.targets]
    orders = {"R1": ids[:11][::-1], "R2": ids[11:]}  # R1 drills its half backwards
    legs = {r: tuple(Activity("drill", h, 100.0 * k, 100.0 * k + 50.0) for k, h in enumerate(o))
            for r, o in orders.items()}
    plan_file = tmp_path / "plan.json"
    save_plan(Plan(inst.name, 2000.0, tuple(RigPlan(r, legs[r]) for r in orders)), plan_file)
    rigs = tmp_path / "rigs"
    code, stdout, _ = run(capsys, "export", inst_file, plan_file, "--iredes", rigs, "--schedule", tmp_path / "s.csv",
                          "--geojson", tmp_path / "p.geojson")
    assert code == 0 and "2 IREDES drill plans" in stdout and "origin 511900,7011900 added" in stdout
    for rid, order in orders.items():
        f = rigs / f"{inst.name}_{rid}.xml"
        assert checksum_ok(f.read_bytes().decode()) is True
        back = read_iredes(f)
        assert [h.id for h in back] == order
        for h in back:
            ref = reference[h.id]
            assert abs(h.x - ref.x) < 1e-6 and abs(h.y - ref.y) < 1e-6 and h.z == ref.z
            assert h.depth == pytest.approx(ref.depth) and h.diameter_mm == ref.diameter_mm
    import csv
    rows = {r["hole"]: r for r in csv.DictReader(open(tmp_path / "s.csv", newline=""))}
    assert float(rows["PA1"]["easting"]) == pytest.approx(reference["PA1"].x, abs=1e-6)
    assert float(rows["PA1"]["elevation"]) == reference["PA1"].z
    hole = next(f for f in json.loads((tmp_path / "p.geojson").read_text())["features"]
                if f["properties"].get("hole") == "PA1")
    assert hole["geometry"]["coordinates"] == pytest.approx([reference["PA1"].x, reference["PA1"].y], abs=1e-6)
    code, _, err = run(capsys, "export", inst_file, plan_file, "--iredes", rigs)
    assert code == 5 and "file exists" in err
