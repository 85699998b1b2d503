"""dp3 check: each kind of problem caught on a purpose-built bench, and the command's exit codes."""
from __future__ import annotations

import copy
import json

import numpy as np
from hypothesis import given, settings, strategies as st

from dp3_cp.check import KINDS, CheckProblem, check_instance, feasible_headings, summarize
from dp3_cp.cli.main import main
from dp3_cp.geometry import footprint_corners
from dp3_cp.instance import parse_instance

# fence 80 x 60 m; two holes; two rigs parked side by side east of the holes, facing west
BASE = {
    "format": "dp3-instance/1",
    "name": "checkme",
    "geofence": [[-20, -20], [60, -20], [60, 40], [-20, 40]],
    "targets": [{"id": "T1", "x": 0, "y": 0}, {"id": "T2", "x": 16, "y": 0}],
    "rigs": [
        {"id": "R1", "model": "pitviper-311", "start": {"x": 40, "y": 0, "heading_deg": 180},
         "park": {"x": 40, "y": 10, "heading_deg": 180}},
        {"id": "R2", "model": "pitviper-311", "start": {"x": 40, "y": 20, "heading_deg": 180},
         "park": {"x": 40, "y": 30, "heading_deg": 180}},
    ],
}


def bench(**changes) -> dict:
    doc = copy.deepcopy(BASE)
    doc.update(copy.deepcopy(changes))
    return doc


def problems(doc: dict) -> list[tuple[str, str]]:
    return [(p.kind, p.id) for p in check_instance(parse_instance(doc, "checkme.json"))]


def set_pose(doc: dict, rig: int, which: str, x: float, y: float, h: float) -> dict:
    doc["rigs"][rig][which] = {"x": x, "y": y, "heading_deg": h}
    return doc


def test_base_bench_is_fine():
    assert problems(BASE) == []
    s = summarize(parse_instance(BASE, "checkme.json"))
    assert (s.holes, s.rigs, s.area_m2, s.headings_min, s.headings_median) == (2, 2, 4800.0, 8, 8.0)


def test_hole_outside_geofence():
    doc = bench(targets=[{"id": "T1", "x": 0, "y": 0}, {"id": "T2", "x": 100, "y": 0}])
    assert problems(doc) == [("hole_outside_geofence", "T2")]


def test_hole_inside_obstacle():
    doc = bench(obstacles=[[[14, -2], [18, -2], [18, 2], [14, 2]]])
    assert problems(doc) == [("hole_in_obstacle", "T2")]


def test_hole_too_close_to_the_fence_has_no_heading():
    doc = bench(targets=[{"id": "T1", "x": -19.5, "y": 0}, {"id": "T2", "x": 16, "y": 0}])
    assert problems(doc) == [("hole_no_heading", "T1")]


def test_heading_rule_with_a_blocked_heading():
    # heading 0 at T2 puts the rig's rear over x in [3, 16]: an obstacle there blocks it
    blocker = [[[5, -1], [8, -1], [8, 1], [5, 1]]]
    assert problems(bench(obstacles=blocker)) == []
    assert problems(bench(obstacles=blocker, rules={"headings": {"T2": [0]}})) == [("hole_no_heading", "T2")]
    assert problems(bench(obstacles=blocker, rules={"headings": {"T2": [0, 180]}})) == []
    heads = feasible_headings(parse_instance(bench(obstacles=blocker), "x.json"))
    assert heads["T2"] == (45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
    assert heads["T1"] == (0.0, 45.0, 90.0, 135.0, 225.0, 270.0, 315.0)  # facing west, its rear covers it too


def test_headings_count_only_rigs_allowed_to_drill_the_hole():
    # T1 is 12.5 m from the west fence and may only be drilled facing east: the rear of a
    # pitviper-311 (13.0 m behind the bit) does not fit, that of a pitviper-271 (11.7 m) does
    doc = bench(targets=[{"id": "T1", "x": -7.5, "y": 0}, {"id": "T2", "x": 16, "y": 0}],
                rules={"headings": {"T1": [0]}})
    doc["rigs"][0]["model"] = "pitviper-271"
    assert problems(doc) == []
    doc["rules"]["forbid"] = {"R1": ["T1"]}
    assert problems(doc) == [("hole_no_heading", "T1")]


def test_hole_forbidden_to_every_rig_but_a_rig_may_drill_nothing():
    assert problems(bench(rules={"forbid": {"R2": ["T1", "T2"]}})) == []
    assert problems(bench(rules={"forbid": {"R1": ["T1"], "R2": ["T1", "T2"]}})) == \
        [("hole_forbidden_to_all", "T1")]


def test_pose_outside_geofence():
    doc = set_pose(bench(), 0, "start", 55, 0, 180)  # the rear reaches x = 68 > 60
    assert problems(doc) == [("pose_outside_geofence", "R1")]


def test_pose_meets_obstacle():
    doc = bench(obstacles=[[[45, 28], [47, 28], [47, 29], [45, 29]]])
    assert problems(doc) == [("pose_in_obstacle", "R2")]


def test_poses_of_two_rigs_overlap():
    doc = set_pose(bench(), 1, "park", 40, 3, 180)  # R2's park overlaps R1's start
    found = check_instance(parse_instance(doc, "x.json"))
    assert [(p.kind, p.id) for p in found] == [("pose_overlap", "R1")]
    assert "park footprint of R2" in found[0].message


def test_start_and_park_of_one_rig_may_coincide():
    doc = set_pose(bench(), 0, "park", 40, 0, 180)
    assert problems(doc) == []


def test_park_on_a_pile():
    doc = set_pose(bench(), 0, "park", 17, 0, 0)  # the rig's body lies over T2
    assert problems(doc) == [("park_on_pile", "R1")]
    assert "T2" in check_instance(parse_instance(doc, "x.json"))[0].message


def test_problem_kinds_are_listed_and_readable():
    p = CheckProblem("hole_no_heading", "T7", "no heading fits")
    assert p.kind in KINDS
    assert str(p) == "T7: no heading fits [hole_no_heading]"


# -- the command ------------------------------------------------------------------------

def write(tmp_path, doc, name="b.json"):
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path


def test_cli_ok_prints_a_summary(tmp_path, capsys):
    assert main(["check", str(write(tmp_path, BASE))]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    assert "2 holes, 2 rigs" in out and "min 8 median 8" in out


def test_cli_infeasible_one_line_per_problem(tmp_path, capsys):
    doc = bench(targets=[{"id": "T1", "x": -19.5, "y": 0}, {"id": "T2", "x": 100, "y": 0}])
    doc = set_pose(doc, 1, "start", 55, 20, 180)
    assert main(["check", str(write(tmp_path, doc))]) == 3
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "b.json" in ln]
    assert len(lines) == 3
    assert any("T1" in ln and "hole_no_heading" in ln for ln in lines)
    assert any("T2" in ln and "hole_outside_geofence" in ln for ln in lines)
    assert any("R2" in ln and "pose_outside_geofence" in ln for ln in lines)


def test_cli_malformed_json_exits_2_without_traceback(tmp_path, capsys):
    assert main(["check", str(write(tmp_path, '{"format": "dp3-instance/1", "targets": [}'))]) == 2
    err = capsys.readouterr().err
    assert "b.json" in err and "not valid JSON" in err and "Traceback" not in err


def test_cli_bad_key_is_named(tmp_path, capsys):
    doc = bench(targets=[{"id": "T1", "x": "12,5", "y": 0}, {"id": "T2", "x": 16, "y": 0}])
    assert main(["check", str(write(tmp_path, doc))]) == 2
    assert 'targets[0].x: expected a number, got "12,5"' in capsys.readouterr().err


def test_cli_missing_file_exits_2(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.json")]) == 2
    assert "file not found" in capsys.readouterr().err


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-25.0, 65.0), y=st.floats(-25.0, 45.0), h=st.floats(0.0, 360.0))
def test_pose_outside_agrees_with_the_corners(x, y, h):
    """A start pose is reported outside exactly when a corner of its footprint leaves the (rectangular) fence."""
    doc = set_pose(bench(), 0, "start", x, y, h)
    inst = parse_instance(doc, "x.json")
    pose = inst.rig("R1").start
    c = footprint_corners(np.array([pose.x]), np.array([pose.y]), np.array([pose.heading]), inst.model_of("R1"))[0]
    margin = 1e-2  # away from the boundary, where the 1 mm shrink decides
    inside = (c[:, 0] > -20 + margin).all() and (c[:, 0] < 60 - margin).all() and \
        (c[:, 1] > -20 + margin).all() and (c[:, 1] < 40 - margin).all()
    outside = (c[:, 0] < -20 - margin).any() or (c[:, 0] > 60 + margin).any() or \
        (c[:, 1] < -20 - margin).any() or (c[:, 1] > 40 + margin).any()
    kinds = {(p.kind, p.id) for p in check_instance(inst)}
    if inside:
        assert ("pose_outside_geofence", "R1") not in kinds
    if outside:
        assert ("pose_outside_geofence", "R1") in kinds
