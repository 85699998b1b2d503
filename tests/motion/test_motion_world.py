"""The collision world's raster of certainly clear bit positions: never too large, never empty."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely

from dp3_cp.instance import load_instance
from dp3_cp.motion.world import RASTER_CELL, CollisionWorld

CORPUS = Path(__file__).resolve().parents[2] / "instances" / "corpus"


@pytest.mark.parametrize("name", ["c06_curved_63h4r", "c18_obstacles_87h4r", "c15_l_fence_43h3r"])
def test_raster_cells_are_clear_at_every_heading_and_deep_cells_are_in_it(name):
    inst = load_instance(CORPUS / f"{name}.json")
    world = CollisionWorld(inst, inst.model_of(inst.rigs[0].id))
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = world.fence.bounds
    x = rng.uniform(x0, x1, 20000)
    y = rng.uniform(y0, y1, 20000)
    clear = world.bits_clear(x, y)
    assert clear.sum() > 1000, "the raster must hold the bench's interior"
    # any bit position in a clear cell, at any heading: the footprint grown by the margin is inside
    # the fence and off every obstacle (the exact check agrees)
    h = rng.uniform(-np.pi, np.pi, int(clear.sum()))
    assert world.footprints_ok(x[clear], y[clear], h).all()
    # and a point farther from every boundary than the circumradius plus a cell and a margin is in it
    edges = world.fence.boundary if world.obstacles is None else shapely.union(world.fence.boundary,
                                                                                world.obstacles.boundary)
    inside = shapely.contains_xy(world.fence, x, y)
    if world.obstacles is not None:
        inside &= ~shapely.contains_xy(world.obstacles, x, y)
    deep = inside & (shapely.distance(edges, shapely.points(x, y)) > world.circumradius + 2 * RASTER_CELL + 0.5)
    assert deep.sum() > 500
    assert clear[deep].all()


@pytest.mark.parametrize("name", ["c06_curved_63h4r", "c15_l_fence_43h3r", "c16_obstacles_55h2r",
                                  "c41_large_240h5r"])
def test_the_footprint_test_answers_as_shapely_on_its_polygons(name):
    """``footprints_ok`` (corners in the fence, then the ring edges near each bit against the rectangle,
    by hand; calls on few footprints: shapely on their polygons) gives shapely's answer on the footprint
    polygons (inside the fence, off every obstacle): curved and L-shaped fences and obstacles,
    footprints scattered over the bench and crowded round every boundary, at the slacks the screens
    use, in one call and in calls of ten."""
    from dp3_cp.geometry import footprint_polygons

    inst = load_instance(CORPUS / f"{name}.json")
    model = inst.model_of(inst.rigs[0].id)
    world = CollisionWorld(inst, model)
    rng = np.random.default_rng(11)
    x0, y0, x1, y1 = world.fence.bounds
    xs, ys = [rng.uniform(x0, x1, 4000)], [rng.uniform(y0, y1, 4000)]
    rings = [world.fence.exterior] + ([g.exterior for g in getattr(world.obstacles, "geoms", [world.obstacles])]
                                      if world.obstacles is not None else [])
    for ring in rings:
        pts = shapely.line_interpolate_point(ring, rng.uniform(0, ring.length, 4000))
        xs.append(shapely.get_x(pts) + rng.normal(0, 6, 4000))
        ys.append(shapely.get_y(pts) + rng.normal(0, 6, 4000))
    x, y = np.concatenate(xs), np.concatenate(ys)
    h = rng.uniform(-np.pi, np.pi, len(x))
    for slack in (0.0, 0.05):
        polys = footprint_polygons(x, y, h, model, world.margin - slack)
        want = shapely.contains(world.fence, polys)
        if world.obstacles is not None:
            want &= ~shapely.intersects(world.obstacles, polys)
        assert 0.1 * len(x) < want.sum() < 0.9 * len(x)  # both answers well represented
        assert (world.footprints_ok(x, y, h, slack) == want).all()
        few = [world.footprints_ok(x[k:k + 10], y[k:k + 10], h[k:k + 10], slack) for k in range(0, 2000, 10)]
        assert (np.concatenate(few) == want[:2000]).all()  # calls on few footprints (shapely's polygons)


def test_a_segment_meets_a_box_when_it_crosses_touches_or_lies_in_it():
    """``segments_meet_boxes`` on hand-made segments against the box [-1, 2] x [-1, 1]: crossing it,
    inside it, touching a corner, beside it, and one whose bounding box overlaps the box's while the
    segment passes the corner by (only the third separating axis, the segment's normal, tells)."""
    from dp3_cp.geometry import segments_meet_boxes

    seg = np.array([[-3.0, 0.0, 3.0, 0.2], [0.5, 0.5, 0.6, 0.7], [3.0, 2.0, 2.0, 1.0], [3.0, -3.0, 3.0, 3.0],
                    [1.5, 2.0, 3.0, 0.5], [-1.0, 1.0, 2.0, 1.0]])
    got = segments_meet_boxes(seg[:, 0], seg[:, 1], seg[:, 2], seg[:, 3], -1.0, 2.0, 1.0)
    assert got.tolist() == [True, True, True, False, False, True]


@pytest.mark.parametrize("step", [0.25, 0.5])
def test_the_fast_pile_test_answers_as_the_full_one(step):
    """``meets_holes`` (holes out of reach dropped, every k-th sample first) gives the answer of the
    full distance test on real candidate paths around every pile of a bench, hits and misses both, and
    ``touched`` names exactly the holes the full test finds; at the coarsest sample step too."""
    from dp3_cp.motion import path as pth
    from dp3_cp.motion.planner import LocalPlanner

    inst = load_instance(CORPUS / "c18_obstacles_87h4r.json")
    model = inst.model_of(inst.rigs[0].id)
    world = CollisionWorld(inst, model)
    planner = LocalPlanner(model)
    ts = inst.targets
    everything = np.arange(len(ts))
    met = missed = 0
    for a, b in zip(ts[:40], ts[1:41]):
        goal = (b.x - a.x, b.y - a.y, np.pi / 2)  # from a at heading 0 to b at 90 deg, in a's frame
        for cand in planner.candidates(goal, True, 1)[:6]:
            path, _ = pth.sample(cand.segments, model, step, start=(a.x, a.y, 0.0))
            others = everything[[t.id not in (a.id, b.id) for t in ts]]
            full = world.hole_distances(path, others).min(axis=0)
            want = bool(full.min() < world.touch_dist)
            assert world.meets_holes(path, others) == want
            met, missed = met + want, missed + (not want)
            touched = world.touched(path, float(np.hypot(path[:, 1] - a.x, path[:, 2] - a.y).max()) + world.circumradius,
                                    (a.id, b.id))
            assert touched == frozenset(ts[k].id for k in others[full < world.touch_dist])
    assert met and missed  # both answers were tested
