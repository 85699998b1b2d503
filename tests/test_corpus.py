"""The general bench layout of the generator and the generality corpus (instances/corpus/).

Each new generator feature on a small bench: it loads, passes ``dp3 check``, has
the feature, and rebuilds exactly from its description. The committed corpus:
its index matches the files, every feasible bench passes the check, the
deliberately infeasible ones are found (or, walled in, left to the planner). A
few tiny corpus benches are solved by the CP planner and every plan goes
through the verifier.
"""
from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely

from dp3_cp.bench import corpus as bench_corpus
from dp3_cp.bench.corpus import run_case, summary
from dp3_cp.check import check_instance
from dp3_cp.cli.main import main
from dp3_cp.corpus import features, load_index
from dp3_cp.errors import InputError
from dp3_cp.generate import GeneratorParams, Margins, generate, instance_doc, params_from_description, regenerate
from dp3_cp.geometry import footprint_polygons
from dp3_cp.instance import load_instance

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT / "instances" / "corpus"
CACHE = ROOT / ".dp3_cache" / "oracle"  #: git-ignored; the oracle's tables persist here between runs
BASE = GeneratorParams(name="g", holes_per_row=(4, 4, 4), rigs=2, decimals=3, margins=Margins(40.0, 40.0, 40.0, 40.0))


def xy(inst) -> np.ndarray:
    return np.array([[t.x, t.y] for t in inst.targets])


def pose_polys(inst) -> np.ndarray:
    out = []
    for r in inst.rigs:
        m = inst.model_of(r.id)
        for q in (r.start, r.park):
            out.append(footprint_polygons(np.array([q.x]), np.array([q.y]), np.array([q.heading]), m)[0])
    return np.array(out)


def built(p: GeneratorParams):
    """The bench of ``p``, after the checks every generated bench must pass."""
    inst = generate(p)
    assert check_instance(inst) == []
    assert params_from_description(inst.description) == p
    assert instance_doc(regenerate(inst)) == instance_doc(inst)
    polys = pose_polys(inst)
    gap = shapely.distance(polys[:, None], shapely.points(xy(inst))[None, :]).min()
    assert gap >= p.rig_gap - 1e-6  # start and park poses leave the pattern alone
    inter = shapely.intersects(polys[:, None], polys[None, :])
    assert not inter[~np.eye(len(polys), dtype=bool)].any()
    return inst


def to_pattern_frame(pts: np.ndarray, rotation_deg: float) -> np.ndarray:
    a = -math.radians(rotation_deg)
    return pts @ np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]).T


@pytest.mark.parametrize("rotation", [23.0, 151.5, -97.0])
def test_rotated_with_corner_starts(rotation):
    p = replace(BASE, rotation_deg=rotation, start_sides=("ends-first", "starts-last"), park_sides=("ends-last",))
    inst = built(p)
    holes = to_pattern_frame(xy(inst), rotation)
    r1 = to_pattern_frame(np.array([[inst.rigs[0].start.x, inst.rigs[0].start.y]]), rotation)[0]
    r2 = to_pattern_frame(np.array([[inst.rigs[1].start.x, inst.rigs[1].start.y]]), rotation)[0]
    assert r1[0] > holes[:, 0].max() and r1[1] < holes[:, 1].min()  # beyond the row ends, beside row 1
    assert r2[0] < holes[:, 0].min() and r2[1] > holes[:, 1].max()  # beyond the row starts, beside the last row
    for r in inst.rigs:
        q = to_pattern_frame(np.array([[r.park.x, r.park.y]]), rotation)[0]
        assert q[0] > holes[:, 0].max() and q[1] > holes[:, 1].max()
    assert "corner_starts" in features(p, inst) and "rotated" in features(p, inst)


def test_starts_on_the_sides_face_the_pattern():
    inst = built(replace(BASE, start_sides=("first", "last"), park_sides=("starts",)))
    holes = xy(inst)
    assert inst.rigs[0].start.y < holes[:, 1].min() and inst.rigs[1].start.y > holes[:, 1].max()
    assert inst.rigs[0].start.heading_deg == pytest.approx(90.0)
    assert inst.rigs[1].start.heading_deg == pytest.approx(270.0)
    assert all(r.park.x < holes[:, 0].min() and abs(r.park.heading_deg) == pytest.approx(180.0) for r in inst.rigs)


@pytest.mark.parametrize("radius", [120.0, -400.0])
def test_curved_rows_lie_on_concentric_arcs(radius):
    p = replace(BASE, holes_per_row=(6, 6, 6), pattern="square", arc_radius=radius, start_sides=("ends", "starts"))
    inst = built(p)
    cx = 16.0 * 5 / 2
    pts = xy(inst).reshape(3, 6, 2)
    dist = np.hypot(pts[..., 0] - cx, pts[..., 1] + radius)
    assert np.allclose(dist, np.abs(radius + 14.0 * np.arange(3))[:, None], atol=2e-3)
    assert np.allclose(np.hypot(*np.diff(pts[0], axis=0).T), 2 * abs(radius) * math.sin(16.0 / abs(radius) / 2), atol=2e-3)
    fence = inst.geofence_polygon()
    assert fence.convex_hull.area > fence.area * (1 + 1e-3) if radius > 0 else True
    assert "curved" in features(p, inst)


def test_l_shaped_fence_drops_holes_by_the_notch():
    notch = ((40.0, 14.0), (500.0, 14.0), (500.0, 500.0), (40.0, 500.0))
    p = replace(BASE, holes_per_row=(6, 6, 6), fence_notches=(notch,), hole_clearance=16.0, start_sides=("ends",))
    inst = built(p)
    fence = inst.geofence_polygon()
    assert fence.convex_hull.area > 1.1 * fence.area and len(fence.exterior.coords) == 7  # an L
    cut = shapely.Polygon(notch)
    assert shapely.distance(cut, shapely.points(xy(inst))).min() >= 16.0
    assert 6 < len(inst.targets) < 18
    assert "l_fence" in features(p, inst)


def test_obstacle_inside_the_pattern_drops_nearby_holes():
    ob = ((28.0, 10.0), (42.0, 10.0), (42.0, 18.0), (28.0, 18.0))  # parked equipment among rows 1-2
    p = replace(BASE, holes_per_row=(6, 6, 6), obstacles=(ob,), hole_clearance=6.0)
    inst = built(p)
    assert len(inst.obstacles) == 1
    d = shapely.distance(shapely.Polygon(ob), shapely.points(xy(inst)))
    assert d.min() >= 6.0 and len(inst.targets) < 18
    assert "obstacles" in features(p, inst)


def test_random_pattern_keeps_its_min_spacing():
    p = replace(BASE, pattern="random", holes_per_row=(5, 5, 5), min_spacing=16.0, seed=4)
    inst = built(p)
    pts = xy(inst)
    assert len(pts) == 15
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1]) + np.eye(15) * 1e9
    assert d.min() >= 16.0 - 1e-3
    rows = np.unique(np.round(pts[:, 1], 3))
    assert len(rows) > 3  # not on a lattice
    other = generate(replace(p, seed=5))
    assert not np.array_equal(xy(other), pts)


def test_seeded_rules():
    p = replace(BASE, rigs=3, start_sides=("ends", "starts", "first"),
                auto_rules={"drill_last": 2, "forbid": 4, "headings": 3})
    inst = built(p)
    rules = inst.rules
    assert len(rules.drill_last) == 2
    (rig, tids), = rules.forbid.items()
    assert rig in {r.id for r in inst.rigs} and len(tids) == 4
    assert len(rules.headings) == 3
    grid = set(inst.settings.heading_grid_deg())
    assert all(1 <= len(h) <= 2 and set(h) <= grid for h in rules.headings.values())
    with pytest.raises(InputError, match="at least 2 rigs"):
        generate(replace(p, rigs=1, start_sides=("ends",)))


@pytest.mark.parametrize("kind, found", [("forbidden_hole", "hole_forbidden_to_all"),
                                         ("park_blocked", "pose_in_obstacle"), ("walled_in", None)])
def test_deliberately_infeasible(kind, found):
    inst = generate(replace(BASE, holes_per_row=(6, 6, 6), infeasible=kind))
    kinds = {c.kind for c in check_instance(inst)}
    if found:
        assert found in kinds
    else:  # the walled-in hole's footprint fits: dp3 check cannot tell, only a planner can
        assert kinds == set()
        assert len(inst.obstacles) == 4


def test_no_room_for_poses_names_the_side():
    with pytest.raises(InputError) as err:
        generate(replace(BASE, rigs=2, start_sides=("first",), margins=Margins(17.0, 17.0, 17.0, 17.0)))
    assert any(pr.path == "start_sides" for pr in err.value.problems), str(err.value)


def test_cli_general_options_and_from(tmp_path):
    out, again = tmp_path / "b.json", tmp_path / "c.json"
    assert main(["generate", "-o", str(out), "--rows", "3", "--holes-per-row", "5", "--rigs", "2",
                 "--rotation", "33", "--arc-radius", "150", "--start-sides", "ends-first,starts",
                 "--margins", "40,40,40,40", "--auto-rules", "drill_last=1,headings=2", "--decimals", "3"]) == 0
    assert main(["generate", "-o", str(again), "--from", str(out)]) == 0
    assert out.read_text() == again.read_text()
    inst = load_instance(out)
    assert len(inst.rules.drill_last) == 1 and inst.rules.headings
    assert main(["generate", "--rows", "2"]) == 2  # no output and no --corpus


def test_committed_corpus_matches_its_index():
    index = load_index(CORPUS)
    files = sorted(q.name for q in CORPUS.glob("*.json") if q.name != "index.json")
    assert sorted(e["file"] for e in index) == files and len(files) >= 40
    tags = [t for e in index for t in e["features"]]
    for tag in ("rotated", "curved", "l_fence", "obstacles", "random", "rules", "corner_starts", "side_starts",
                "many_rigs", "large", "small_rigs"):
        assert tags.count(tag) >= 3, tag
    assert 2 <= sum(e["expected"] == "infeasible" for e in index) <= 4
    assert all(1 <= e["rigs"] <= 6 and 4 <= e["holes"] <= 400 for e in index)
    assert sum(10 <= e["holes"] <= 120 for e in index) > len(index) / 2


def test_committed_corpus_passes_check():
    for e in load_index(CORPUS):
        if e["holes"] > 120:
            continue  # the large ones: by dp3 bench corpus
        inst = load_instance(CORPUS / e["file"])
        assert len(inst.targets) == e["holes"] and len(inst.rigs) == e["rigs"]
        fence = inst.geofence_polygon()
        assert all(fence.contains(ob) for ob in inst.obstacle_polygons()), e["name"]
        problems = check_instance(inst)
        assert bool(problems) == (e["defect"] in ("forbidden_hole", "park_blocked")), (e["name"], problems)


@pytest.mark.parametrize("name", ["c03_rotated_10h1r", "c47_tiny_8h2r"])
def test_corpus_bench_rebuilds_exactly(name):
    path = CORPUS / f"{name}.json"
    assert instance_doc(regenerate(load_instance(path))) == json.loads(path.read_text())


#: tiny corpus benches the CP planner of main solves within the test limit (c48 needed 20 s and c47, c50 had no
#: plan in 10-30 s on the loaded 2-core machine: see docs/CORPUS.md); add more as the planner improves
SOLVED = ["c49_tiny_6h1r"]


@pytest.mark.parametrize("name", SOLVED)
def test_tiny_corpus_bench_solved_and_verified(name):
    row = run_case(str(CORPUS / f"{name}.json"), "cp", 8.0, 0, str(CACHE))
    assert row["status"] in ("OPTIMAL", "FEASIBLE"), row
    assert row["verified"], row  # run_case puts the plan through dp3_cp.verify.verify
    assert row["ttc_s"] >= row["bound_s"] - 1e-6
    assert row["ratio"] >= 1.0 - 1e-9


def test_infeasible_corpus_bench_is_diagnosed_by_check():
    row = run_case(str(CORPUS / "c45_infeasible_park_blocked_24h1r.json"), "cp", 5.0, 0)
    assert row["expected"] == "infeasible" and row["status"] == "CHECK" and row["diagnosed"]
    assert "R1" in row["note"]
    s = summary([row])
    assert (s["infeasible"], s["diagnosed"]) == (1, 1)


def test_bench_corpus_cli_writes_table_and_summary(tmp_path, capsys, monkeypatch):
    name = "c44_infeasible_forbidden_hole_12h1r"  # found by dp3 check: no solve, so fast
    # the case in this process (a fresh one costs a full import of the package)
    monkeypatch.setattr(bench_corpus, "run_isolated",
                        lambda path, solver, limit, seed, timeout, cache_dir=None: run_case(path, solver, limit, seed))
    assert main(["bench", "corpus", "--only", name, "--out", str(tmp_path), "--time-limit", "5"]) == 0
    out = capsys.readouterr().out
    assert "bench 1/1" in out and "infeasible diagnosed 1/1" in out
    doc = json.loads((tmp_path / "corpus.json").read_text())
    assert doc["complete"] and doc["summary"]["diagnosed"] == 1 and doc["rows"][0]["bench"] == name
    assert (tmp_path / "corpus.csv").read_text().startswith("bench,holes,rigs")
    assert main(["bench", "corpus", "--only", name, "--out", str(tmp_path)]) == 5  # never overwrites
