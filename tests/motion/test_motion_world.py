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
