"""Motions through staging poses (motion/via.py) on the corpus's small-rig bench, where rows 4 m apart leave
no room for a lane change beside the piles and the park poses face away from the pattern."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from dp3_cp.geometry import footprint_polygons
from dp3_cp.instance import Pose, load_instance
from dp3_cp.motion.api import Endpoint
from dp3_cp.motion.oracle import Oracle, OracleParams
from dp3_cp.motion.via import lane_poses
from dp3_cp.realise import RigSchedule, Visit, realise
from dp3_cp.verify import verify

BENCH = Path(__file__).resolve().parents[2] / "instances" / "corpus" / "c54_small_rigs_43h2r.json"
ROWS = [[f"T{i:03d}" for i in range(a, b + 1)] for a, b in ((1, 9), (10, 17), (18, 26), (27, 34), (35, 43))]
WEST = 3  #: the heading index facing along the rows, away from the open strip where the rigs start and park


@pytest.fixture(scope="module")
def bench():
    return load_instance(BENCH)


@pytest.fixture(scope="module")
def oracle(bench):
    return Oracle(bench)


def _check_motion(tr, oracle, mh, piles):
    """The rules a joined motion keeps, checked on its path independently of the oracle's checks."""
    model = oracle.model_of("R1")
    o, d, p = oracle.pose(tr.origin), oracle.pose(tr.dest), tr.path
    assert np.allclose(p[0, 1:4], [o.x, o.y, o.heading], atol=1e-9)
    assert math.hypot(p[-1, 1] - d.x, p[-1, 2] - d.y) < 1e-9
    assert abs((p[-1, 3] - d.heading + math.pi) % (2 * math.pi) - math.pi) < 1e-9
    assert abs(p[-1, 0] - tr.duration_s) < 1e-6
    assert mh.path_rule_problems(p, model, tr.origin.is_hole) == []
    assert mh.footprints_inside(p, oracle.instance, model)
    for tid in piles:
        t = oracle.instance.target(tid)
        assert mh.min_pile_distance(p, model, t.x, t.y) >= model.pile_radius
    if tr.origin.is_hole:  # clear of its own pile once the straight back-out ends
        t = oracle.instance.target(tr.origin.ref)
        after = np.flatnonzero(p[:, 4] != -1)
        assert len(after) and mh.min_pile_distance(p[after[0]:], model, t.x, t.y) >= model.pile_radius


def test_staging_poses_stand_inside_the_fence_clear_of_every_pile_and_of_the_other_rigs_stands(oracle, bench):
    model = bench.model_of("R1")
    poses, arr = oracle.staging("R1")
    assert len(poses) > 50 and arr.shape == (len(poses), 3)
    polys = footprint_polygons(arr[:, 0], arr[:, 1], arr[:, 2], model, oracle.params.margin)
    assert shapely.contains(bench.geofence_polygon(), polys).all()
    others = shapely.union_all([oracle.footprint(e, "R2") for e in (Endpoint.start("R2"), Endpoint.park("R2"))])
    assert not shapely.intersects(others, polys).any()
    holes = shapely.points([(t.x, t.y) for t in bench.targets])
    gap = np.array([shapely.distance(poly, holes).min() for poly in
                    footprint_polygons(arr[:, 0], arr[:, 1], arr[:, 2], model)])
    assert gap.min() >= model.pile_radius + oracle.params.margin - 1e-9
    # R1's own park stand is no obstacle to it: some of its staging poses overlap it, none of R2's does
    own = oracle.footprint(Endpoint.park("R1"), "R1")
    assert shapely.intersects(own, polys).any()


def test_lane_poses_are_behind_either_end_on_its_heading_nearest_first():
    o, g = Pose(0.0, 0.0, math.pi), Pose(-30.0, 4.0, math.pi)  # both facing west
    arr = np.array([
        [3.0, 0.2, math.pi],      # 0: behind o (east of it), on its lane
        [6.0, 0.0, math.pi],      # 1: behind o, farther
        [-3.0, 0.0, math.pi],     # 2: ahead of o: not on the lane behind it
        [3.0, 2.5, math.pi],      # 3: beside o's lane (2.5 m across)
        [3.0, 0.0, 0.0],          # 4: behind o but facing east
        [-25.0, 4.1, math.pi],    # 5: behind g, on its lane
        [-27.0, 4.0, math.pi],    # 6: behind g, nearer to it
    ])
    got = lane_poses(arr, o, g, 1, 1.45)
    assert [k for k, _ in got] == [6, 0]  # one per lane, the nearest to its end; in order of detour
    got = lane_poses(arr, o, g, 5, 1.45)
    assert sorted(k for k, _ in got) == [0, 1, 5, 6]
    assert [d for _, d in got] == sorted(d for _, d in got)
    assert got[0][1] == pytest.approx(math.hypot(-27.0, 4.0) + 3.0)


def test_a_park_leg_with_no_one_word_motion_around_the_piles_goes_through_a_staging_pose(oracle, bench, mh):
    every = frozenset(t.id for t in bench.targets)
    a, park = Endpoint.hole("T009", WEST), Endpoint.park("R1")
    piles = every - {"T009"}
    assert oracle.one_word("R1", a, park, piles) is None  # one word does not do it
    tr = oracle.transition("R1", a, park, piles)
    assert tr is not None and "|via|" in tr.family and tr.cusps >= 2
    assert tr.avoided == piles and not (tr.touches & piles)
    _check_motion(tr, oracle, mh, piles)
    assert oracle.transition("R1", a, park, piles) is tr  # memoised
    off = Oracle(bench, params=OracleParams(via_positions=0))
    assert off.transition("R1", a, park, piles) is None


def test_a_rig_changes_rows_at_their_open_end_through_a_staging_pose_on_a_lane(oracle, mh):
    piles = frozenset(ROWS[0])
    a, b = Endpoint.hole("T009", WEST), Endpoint.hole("T010", WEST)
    assert oracle.one_word("R1", a, b, piles) is None
    tr = oracle.transition("R1", a, b, piles)
    assert tr is not None and "|via|" in tr.family
    _check_motion(tr, oracle, mh, piles - {"T009"})
    # neighbours are not tried through staging poses (the tables' radius): the lazy loop asks thousands
    near = Endpoint.hole("T002", 0), Endpoint.hole("T003", 4)
    assert math.hypot(*(np.subtract(*[(oracle.pose(e).x, oracle.pose(e).y) for e in near]))) \
        <= oracle.neighbour_radius()
    assert oracle._via_search("R1", *near, frozenset()) is None


def test_one_rig_drills_the_small_rig_bench_row_by_row_and_the_plan_verifies(bench):
    """Three rows each entered from the open strip, drilled far end first while backing out, the rows
    changed and the rig parked through staging poses: realised and verified."""
    holes = [h for row in ROWS[:3] for h in row]
    one = dataclasses.replace(bench, targets=tuple(t for t in bench.targets if t.id in holes), rigs=bench.rigs[:1])
    orc = Oracle(one)
    model = one.model_of("R1")
    here, t, drilled, visits, via = Endpoint.start("R1"), 0.0, frozenset(), [], 0
    for h in holes:
        tr = orc.transition("R1", here, Endpoint.hole(h, WEST), drilled)
        assert tr is not None, (here, h)
        via += "|via|" in tr.family
        visits.append(Visit(h, WEST, t, t + tr.duration_s))
        t += tr.duration_s + model.level_s + one.drill_time(h, model) + model.delevel_s
        here, drilled = Endpoint.hole(h, WEST), drilled | {h}
    park = orc.transition("R1", here, Endpoint.park("R1"), drilled)
    assert park is not None
    assert via >= 2  # the two row changes
    rz = realise(one, orc, [RigSchedule("R1", tuple(visits), t)])
    assert rz.ok, rz.failures
    assert verify(one, rz.plan) == []
