"""A rig starting on a drilled hole (``Rig.start_on_hole``, used by re-planning under execution):
it leaves in reverse as from a hole, is exempt from its own pile only while backing out, and every
other rig's motion keeps clear of that pile."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import shapely

from dp3_cp.geometry import footprint_polygons
from dp3_cp.instance import Instance, Pose, Rig, Target, load_rig_model
from dp3_cp.motion.api import Endpoint
from dp3_cp.motion.oracle import Oracle

MODEL = load_rig_model(Path(__file__).resolve().parents[2] / "models" / "pitviper-311.json")


def _bench(on_hole: bool) -> Instance:
    # R1 stands on a drilled hole at (0, 0) heading 0 deg (its body behind the bit, towards -x);
    # T1 lies 16 m straight ahead. R2 faces west at x = 40 m and drives to T2 past (0, 0).
    targets = (Target("T1", 16.0, 0.0, 15.0), Target("T2", -30.0, 0.0, 15.0))
    rigs = (Rig("R1", MODEL.name, Pose(0.0, 0.0, 0.0), Pose(0.0, 30.0, 0.0), start_on_hole=on_hole),
            Rig("R2", MODEL.name, Pose(40.0, 0.0, math.pi), Pose(40.0, 30.0, math.pi)))
    return Instance(name="start-on-hole", geofence=((-70.0, -45.0), (70.0, -45.0), (70.0, 45.0), (-70.0, 45.0)),
                    targets=targets, rigs=rigs, models={MODEL.name: MODEL})


def _pile_distance(path: np.ndarray, x: float, y: float) -> np.ndarray:
    fps = footprint_polygons(path[:, 1], path[:, 2], path[:, 3], MODEL)
    return shapely.distance(fps, shapely.points(x, y))


def _first_gear(path: np.ndarray) -> float:
    ds = np.hypot(np.diff(path[:, 1]), np.diff(path[:, 2]))
    return float(path[int(np.argmax(ds > 1e-6)), 4])


def test_a_rig_starting_on_a_hole_backs_out_and_then_keeps_off_its_pile():
    east = Endpoint.hole("T1", 0)  # heading 0 deg
    tr = Oracle(_bench(True)).transition("R1", Endpoint.start("R1"), east)
    assert tr is not None
    assert _first_gear(tr.path) == -1.0 and tr.cusps >= 1
    # after the straight back-out (gear -1, heading within 2 deg, rule 18 of RULES.md) clear of the pile
    p = tr.path
    out = next(i for i in range(len(p)) if p[i, 4] != -1 or abs(math.remainder(p[i, 3], 2 * math.pi)) > math.radians(2))
    assert _pile_distance(p[out:], 0.0, 0.0).min() >= MODEL.pile_radius
    # an ordinary start pose at the same place drives straight ahead over it
    plain = Oracle(_bench(False)).transition("R1", Endpoint.start("R1"), east)
    assert plain is not None and _first_gear(plain.path) == 1.0 and plain.cusps == 0
    assert plain.duration_s < tr.duration_s


def test_other_rigs_keep_clear_of_the_pile_under_a_start_on_a_hole():
    west = Endpoint.hole("T2", 4)  # heading 180 deg
    plain = Oracle(_bench(False)).transition("R2", Endpoint.start("R2"), west)
    assert plain is not None and _pile_distance(plain.path, 0.0, 0.0).min() < MODEL.pile_radius
    oracle = Oracle(_bench(True))
    tr = oracle.transition("R2", Endpoint.start("R2"), west)
    assert tr is not None and _pile_distance(tr.path, 0.0, 0.0).min() >= MODEL.pile_radius
    # R1 itself may stand there at the start; its own later motions keep clear of the pile too
    assert oracle.endpoint_ok(Endpoint.start("R1"), MODEL)
    assert oracle.start_piles() == {"R1": Pose(0.0, 0.0, 0.0)}
    back = oracle.transition("R1", Endpoint.hole("T1", 4), Endpoint.hole("T2", 4))
    assert back is not None and _pile_distance(back.path, 0.0, 0.0).min() >= MODEL.pile_radius


def test_a_start_on_a_hole_changes_the_table_cache_key(tmp_path):
    from dp3_cp.motion import store
    a, b = Oracle(_bench(False)), Oracle(_bench(True))
    assert store.part_key(a, MODEL) != store.part_key(b, MODEL)
    # a bench without such rigs keeps its key (caches stay valid)
    c = Oracle(replace(_bench(False), rigs=tuple(replace(r, start_on_hole=False) for r in _bench(True).rigs)))
    assert store.part_key(a, MODEL) == store.part_key(c, MODEL)
