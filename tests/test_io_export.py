"""Exporting a plan: per-hole schedule CSV and GeoJSON (paths split at gear changes, holes, site)."""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Polygon, shape

from dp3_cp.errors import InputError, OutputExistsError
from dp3_cp.io import (SCHEDULE_COLUMNS, check_plan_matches, import_iredes, parse_site, plan_geojson,
                       schedule_csv, schedule_rows, write_plan_geojson, write_schedule_csv)
from dp3_cp.io.geojson import gear_runs
from dp3_cp.plan import Activity, Move, Plan, RigPlan

DATA = Path(__file__).resolve().parent / "data" / "io"


def path(rows):
    """A path array from (t, x, y, heading_deg, gear) rows."""
    a = np.array(rows, dtype=float)
    a[:, 3] = np.radians(a[:, 3])
    return a


def visit(target, t0, drill_s=600.0):
    return [Activity("level", target, t0, t0 + 60.0), Activity("drill", target, t0 + 60.0, t0 + 60.0 + drill_s),
            Activity("delevel", target, t0 + 60.0 + drill_s, t0 + 105.0 + drill_s)]


@pytest.fixture(scope="module")
def instance():
    return import_iredes(DATA / "plan_ns.xml", DATA / "fence.geojson", DATA / "fleet.json")


@pytest.fixture(scope="module")
def plan():
    # R1: start -> H1 (forward), H1 -> H2 (back out, stand for the gear change, forward), H2 -> park
    r1 = [
        Move("start", "H1", path([(0, 20, 95, 270, 1), (40, 20, 70, 270, 1), (80, 30, 40, 0, 1)])),
        *visit("H1", 80.0),
        Move("H1", "H2", path([(785, 30, 40, 0, -1), (790, 28, 40, 0, -1), (795, 26, 40, 0, 1),
                               (800, 26, 40, 0, 1), (810, 36, 40, 0, 1), (830, 46, 40, 90, 1)])),
        *visit("H2", 830.0, drill_s=640.0),
        Move("H2", "park", path([(1575, 46, 40, 90, -1), (1580, 46, 36, 90, -1), (1585, 46, 36, 90, 1),
                                 (1640, 30, 80, 180, 1), (1660, 20, 95, 270, 1)])),
    ]
    # R2: start -> H3 in one forward stretch that includes a wait, H3 -> park; H4 is never visited
    r2 = [
        Move("start", "H3", path([(0, 85, 95, 270, 1), (30, 85, 95, 270, 1), (60, 30, 56, 180, 1)])),
        *visit("H3", 60.0, drill_s=200.0),
        Move("H3", "park", path([(365, 30, 56, 180, -1), (400, 85, 95, 270, -1)])),
    ]
    return Plan("plan_ns", 1660.0, (RigPlan("R1", tuple(r1)), RigPlan("R2", tuple(r2))), {"name": "hand-made"})


def test_gear_runs_split_where_the_gear_changes():
    p = path([(0, 0, 0, 0, -1), (1, 1, 0, 0, -1), (2, 1, 0, 0, 1), (3, 2, 0, 0, 1), (4, 3, 0, 0, -1)])
    assert gear_runs(p) == [(0, 2, -1), (2, 4, 1)]
    assert gear_runs(p[:1]) == []


def test_schedule_rows(instance, plan):
    rows = schedule_rows(instance, plan)
    assert [(r["hole"], r["rig"], r["order"]) for r in rows] == [("H1", "R1", 1), ("H2", "R1", 2),
                                                                  ("H3", "R2", 1), ("H4", None, None)]
    h1, h2, h3, h4 = rows
    assert h1["heading_deg"] == 0.0 and h2["heading_deg"] == 90.0 and h3["heading_deg"] == 180.0
    assert (h1["level_start"], h1["level_end"], h1["drill_start"], h1["drill_end"]) == (80.0, 140.0, 140.0, 740.0)
    assert (h1["delevel_start"], h1["delevel_end"]) == (740.0, 785.0)
    assert h2["drill_end"] - h2["drill_start"] == 640.0
    assert all(h4[c] is None for c in SCHEDULE_COLUMNS if c not in ("hole", "easting", "northing", "elevation"))
    assert (h4["easting"], h4["northing"], h4["elevation"]) == (46.0, 56.0, 249.0)


def test_schedule_csv_columns_and_rows(instance, plan, tmp_path):
    out = tmp_path / "schedule.csv"
    write_schedule_csv(instance, plan, out)
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0].keys()) == SCHEDULE_COLUMNS
    assert len(rows) == len(instance.targets)
    assert rows[0] == {"hole": "H1", "rig": "R1", "order": "1", "heading_deg": "0", "level_start": "80",
                       "level_end": "140", "drill_start": "140", "drill_end": "740", "delevel_start": "740",
                       "delevel_end": "785", "easting": "30.0", "northing": "40.0", "elevation": "250.0"}
    assert rows[3]["hole"] == "H4" and rows[3]["rig"] == "" and rows[3]["drill_start"] == ""
    with pytest.raises(OutputExistsError):
        write_schedule_csv(instance, plan, out)
    write_schedule_csv(instance, plan, out, overwrite=True)


def test_geojson_features_paths_split_at_gear_changes(instance, plan):
    doc = json.loads(json.dumps(plan_geojson(instance, plan)))  # plain JSON, as written
    assert doc["type"] == "FeatureCollection" and "crs" not in doc
    feats = doc["features"]
    kinds = [f["properties"]["kind"] for f in feats]
    assert kinds.count("geofence") == 1 and kinds.count("obstacle") == 1 and kinds.count("hole") == 4
    paths = [f for f in feats if f["properties"]["kind"] == "path"]
    # R1: 1 + 2 + 2 stretches; R2: 1 (its wait adds no split) + 1
    assert [(p["properties"]["rig"], p["properties"]["leg"], p["properties"]["part"], p["properties"]["gear"])
            for p in paths] == [("R1", 0, 0, 1), ("R1", 4, 0, -1), ("R1", 4, 1, 1), ("R1", 8, 0, -1),
                                ("R1", 8, 1, 1), ("R2", 0, 0, 1), ("R2", 4, 0, -1)]
    back_out = paths[1]
    assert back_out["geometry"] == {"type": "LineString", "coordinates": [[30, 40], [28, 40], [26, 40]]}
    assert (back_out["properties"]["t_start"], back_out["properties"]["t_end"]) == (785, 795)
    forward = paths[2]
    # the gear change stands still at (26, 40): the repeated position appears once
    assert forward["geometry"]["coordinates"] == [[26, 40], [36, 40], [46, 40]]
    assert (forward["properties"]["from"], forward["properties"]["to"]) == ("H1", "H2")
    assert paths[5]["geometry"]["coordinates"] == [[85, 95], [30, 56]]


def test_geojson_is_valid_rfc7946_structure(instance, plan):
    doc = plan_geojson(instance, plan)
    for f in doc["features"]:
        assert f["type"] == "Feature" and isinstance(f["properties"], dict)
        g = f["geometry"]
        geom = shape(g)
        assert geom.is_valid
        if g["type"] == "LineString":
            assert len(g["coordinates"]) >= 2
        elif g["type"] == "Polygon":
            ring = g["coordinates"][0]
            assert ring[0] == ring[-1] and len(ring) >= 4
            assert geom.exterior.is_ccw  # RFC 7946: exterior rings counter-clockwise
        else:
            assert g["type"] == "Point" and len(g["coordinates"]) == 2


def test_geojson_holes_carry_their_schedule(instance, plan):
    holes = {f["properties"]["hole"]: f for f in plan_geojson(instance, plan)["features"]
             if f["properties"]["kind"] == "hole"}
    assert holes["H2"]["geometry"]["coordinates"] == [46.0, 40.0]
    assert holes["H2"]["properties"]["rig"] == "R1" and holes["H2"]["properties"]["order"] == 2
    assert holes["H2"]["properties"]["drill_start"] == 890.0
    assert holes["H2"]["properties"]["depth"] == pytest.approx(16.0)
    assert holes["H4"]["properties"]["rig"] is None


def test_geojson_origin_and_site_read_back(instance, plan, tmp_path):
    out = tmp_path / "plan.geojson"
    write_plan_geojson(instance, plan, out, origin=(1000.0, 2000.0))
    with pytest.raises(OutputExistsError):
        write_plan_geojson(instance, plan, out)
    doc = json.loads(out.read_text())
    site = parse_site(doc, out.name)
    assert Polygon(site.geofence).equals(Polygon([(x + 1000, y + 2000) for x, y in instance.geofence]))
    assert len(site.obstacles) == 1
    hole = next(f for f in doc["features"] if f["properties"].get("hole") == "H1")
    assert hole["geometry"]["coordinates"] == [1030.0, 2040.0]


def test_plan_for_another_instance_is_rejected(instance, plan):
    other = Plan("bench27", plan.ttc_s, plan.rigs)
    with pytest.raises(InputError) as exc:
        check_plan_matches(instance, other, "p.json")
    assert [str(p) for p in exc.value.problems] == [
        "p.json: the plan is for bench 'bench27', not 'plan_ns'; give the plan made for this instance"]
    bad = Plan("plan_ns", 0.0, (RigPlan("R9", (Activity("drill", "X1", 0.0, 1.0),)),))
    with pytest.raises(InputError) as exc:
        check_plan_matches(instance, bad, "p.json")
    assert [str(p) for p in exc.value.problems] == [
        "p.json: the plan names bench 'plan_ns' but does not fit it: 1 of its holes (X1) are not in the instance; "
        "its rigs R9 are not in the instance; give the plan made for this instance"]
    check_plan_matches(instance, plan, "p.json")


def test_schedule_csv_text_has_one_line_per_row(instance, plan):
    text = schedule_csv(instance, plan)
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == list(SCHEDULE_COLUMNS) and len(rows) == 1 + 4
    assert math.isclose(float(rows[2][SCHEDULE_COLUMNS.index("drill_end")]), 1530.0)
