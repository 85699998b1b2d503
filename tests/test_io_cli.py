"""``dp3 import`` and ``dp3 export``: exit codes 0 / 2 / 5, messages on stderr, never a traceback."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from dp3_cp.cli.main import main
from dp3_cp.instance import load_instance
from dp3_cp.io import read_collars, read_iredes
from dp3_cp.plan import Activity, Move, Plan, RigPlan, save_plan

DATA = Path(__file__).resolve().parent / "data" / "io"
REAL = Path(__file__).resolve().parent.parent / "instances" / "real"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


def import_args(out: Path, plan: str = "plan_ns.xml", fleet: str = "fleet.json") -> list[str]:
    return ["import", "iredes", str(DATA / plan), "--geofence", str(DATA / "fence.geojson"),
            "--fleet", str(DATA / fleet), "-o", str(out)]


def test_import_iredes_writes_a_valid_instance_and_refuses_to_overwrite(capsys, tmp_path):
    out = tmp_path / "inst.json"
    code, stdout, _ = run(capsys, *import_args(out))
    assert code == 0 and "4 holes, 2 rigs, 1 obstacle" in stdout
    assert [t.id for t in load_instance(out).targets] == ["H1", "H2", "H3", "H4"]
    before = out.read_text()
    code, _, err = run(capsys, *import_args(out))
    assert code == 5 and "file exists" in err and out.read_text() == before
    code, _, _ = run(capsys, *import_args(out), "--force", "--name", "renamed")
    assert code == 0 and load_instance(out).name == "renamed"
    code, stdout, _ = run(capsys, "check", out)
    assert code == 0 and stdout.startswith("ok:")


@pytest.mark.parametrize("plan, expected", [
    ("bad_not_xml.xml", "error: bad_not_xml.xml: not well-formed XML"),
    ("bad_root.xml", "error: bad_root.xml: (root element): expected <DRPPlan>"),
    ("bad_missing_pointx.xml", "error: bad_missing_pointx.xml: DrillPlan/Hole[2]/StartPoint/PointX: missing"),
    ("bad_number.xml", 'error: bad_number.xml: DrillPlan/Hole[3]/StartPoint/PointX: expected a number, got "abc"'),
])
def test_import_of_malformed_iredes_exits_2(capsys, tmp_path, plan, expected):
    code, _, err = run(capsys, *import_args(tmp_path / "i.json", plan=plan))
    assert code == 2 and err.startswith(expected)
    assert not (tmp_path / "i.json").exists()


def test_import_with_bad_fleet_exits_2_naming_key_paths(capsys, tmp_path):
    code, _, err = run(capsys, *import_args(tmp_path / "i.json", fleet="fleet_bad.json"))
    assert code == 2
    assert 'error: fleet_bad.json: rigs[0].start.x: expected a number, got "a"' in err.splitlines()


def test_import_csv_with_columns_and_missing_column(capsys, tmp_path):
    out = tmp_path / "c.json"
    base = ["--geofence", DATA / "fence.geojson", "--fleet", DATA / "fleet.json", "-o", out]
    code, _, err = run(capsys, "import", "csv", DATA / "collars_missing_column.csv", *base)
    assert code == 2 and "missing column Northing" in err and "columns found: 'HoleID', 'Easting', 'Elevation'" in err
    code, _, err = run(capsys, "import", "csv", DATA / "collars_named.csv", *base, "--columns", "HoleID")
    assert code == 2 and "--columns" in err
    code, _, _ = run(capsys, "import", "csv", DATA / "collars_named.csv", *base,
                     "--columns", "HoleID=Name,Easting=X,Northing=Y,Depth=Length")
    assert code == 0 and [t.id for t in load_instance(out).targets] == ["D1", "D2"]


def test_import_wrong_axis_order_exits_2_with_a_hint(capsys, tmp_path):
    code, _, err = run(capsys, "import", "iredes", REAL / "p7_b12.xml", "--geofence", REAL / "p7_b12_fence.geojson",
                       "--fleet", REAL / "fleet.json", "-o", tmp_path / "r.json", "--axis-order", "en")
    assert code == 2 and "pass --axis-order ne" in err


def test_import_real_example_with_origin_then_export_back_to_the_mine_grid(capsys, tmp_path):
    inst = tmp_path / "real.json"
    code, _, _ = run(capsys, "import", "iredes", REAL / "p7_b12.xml", "--geofence", REAL / "p7_b12_fence.geojson",
                     "--fleet", REAL / "fleet.json", "-o", inst, "--origin", "auto")
    assert code == 0
    code, stdout, _ = run(capsys, "export", inst, "--iredes", tmp_path / "b.xml", "--csv", tmp_path / "b.csv",
                          "--origin", "512300,7012400", "--elevation", "1245")
    assert code == 0 and "b.xml" in stdout and "b.csv" in stdout
    original = read_iredes(REAL / "p7_b12.xml")
    for back in (read_iredes(tmp_path / "b.xml"), read_collars(tmp_path / "b.csv")):
        assert [h.id for h in back] == [h.id for h in original]
        assert np.allclose([(h.x, h.y, h.depth) for h in back], [(h.x, h.y, h.depth) for h in original],
                           atol=1e-6, rtol=0)
    code, _, err = run(capsys, "export", inst, "--iredes", tmp_path / "b.xml")
    assert code == 5 and "b.xml: file exists" in err


def _small_plan() -> Plan:
    def path(rows):
        a = np.array(rows, dtype=float)
        a[:, 3] = np.radians(a[:, 3])
        return a
    legs = (Move("start", "H1", path([(0, 20, 95, 270, 1), (80, 30, 40, 0, 1)])),
            Activity("level", "H1", 80.0, 140.0), Activity("drill", "H1", 140.0, 740.0),
            Activity("delevel", "H1", 740.0, 785.0),
            Move("H1", "park", path([(785, 30, 40, 0, -1), (790, 26, 40, 0, -1), (795, 26, 40, 0, 1),
                                     (900, 20, 95, 270, 1)])))
    return Plan("plan_ns", 900.0, (RigPlan("R1", legs), RigPlan("R2", ())), {"name": "hand-made"})


def test_export_plan_schedule_and_geojson(capsys, tmp_path):
    inst = tmp_path / "inst.json"
    assert run(capsys, *import_args(inst))[0] == 0
    plan = tmp_path / "plan.json"
    save_plan(_small_plan(), plan)
    sched, gj = tmp_path / "s.csv", tmp_path / "p.geojson"
    code, _, _ = run(capsys, "export", inst, plan, "--schedule", sched, "--geojson", gj)
    assert code == 0
    with open(sched, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and rows[0]["hole"] == "H1" and rows[0]["drill_end"] == "740"
    doc = json.loads(gj.read_text())
    paths = [f for f in doc["features"] if f["properties"]["kind"] == "path"]
    assert [p["properties"]["gear"] for p in paths] == [1, -1, 1]
    # one existing output: nothing is written, exit 5
    sched.unlink()
    code, _, err = run(capsys, "export", inst, plan, "--schedule", sched, "--geojson", gj)
    assert code == 5 and not sched.exists()


def test_export_usage_errors_exit_2(capsys, tmp_path):
    inst = tmp_path / "inst.json"
    assert run(capsys, *import_args(inst))[0] == 0
    code, _, err = run(capsys, "export", inst)
    assert code == 2 and "nothing to export" in err
    code, _, err = run(capsys, "export", inst, "--schedule", tmp_path / "s.csv")
    assert code == 2 and "give PLAN.json" in err
    code, _, err = run(capsys, "export", inst, "--csv", tmp_path / "c.csv", "--origin", "auto")
    assert code == 2 and "--origin" in err
    other = tmp_path / "other.json"
    save_plan(Plan("bench27", 0.0, ()), other)
    code, _, err = run(capsys, "export", inst, other, "--schedule", tmp_path / "s.csv")
    assert code == 2 and "other.json: the plan is for bench 'bench27', not 'plan_ns'" in err
    code, _, err = run(capsys, "export", tmp_path / "missing.json", "--csv", tmp_path / "c.csv")
    assert code == 2 and "file not found" in err
