"""The bench generator: pattern layout, jitter, rotation, margins, subsets, obstacles, rigs."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import given, settings, strategies as st

from dp3_cp.errors import InputError
from dp3_cp.generate import (GeneratorParams, Margins, generate, params_from_description, params_from_json,
                             regenerate)
from dp3_cp.geometry import footprint_polygons

BASE = GeneratorParams(name="g", holes_per_row=(5, 5, 5), spacing=16.0, burden=14.0, rigs=2)


def xy(inst) -> np.ndarray:
    return np.array([[t.x, t.y] for t in inst.targets])


def to_pattern_frame(pts: np.ndarray, rotation_deg: float) -> np.ndarray:
    a = -math.radians(rotation_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return pts @ rot.T


def test_counts_ids_and_depth():
    inst = generate(replace(BASE, holes_per_row=(4, 3, 2), depth=12.5))
    assert len(inst.targets) == 9
    assert [t.id for t in inst.targets] == [f"T{k:03d}" for k in range(1, 10)]
    assert all(t.depth == 12.5 for t in inst.targets)
    assert inst.settings.default_depth == 12.5
    assert [r.id for r in inst.rigs] == ["R1", "R2"]
    assert all(r.model == "pitviper-311" for r in inst.rigs)


def test_spacing_burden_and_stagger():
    inst = generate(replace(BASE, spacing=12.0, burden=9.0, pattern="staggered"))
    p = xy(inst).reshape(3, 5, 2)
    assert np.allclose(np.diff(p[:, :, 0], axis=1), 12.0)  # spacing along each row
    assert np.allclose(p[:, :, 1], np.array([0.0, 9.0, 18.0])[:, None])  # burden between rows
    assert np.allclose(p[1, :, 0] - p[0, :, 0], 6.0)  # odd rows shifted by half the spacing
    assert np.allclose(p[2, :, 0], p[0, :, 0])


def test_square_pattern_has_no_offset():
    p = xy(generate(replace(BASE, pattern="square"))).reshape(3, 5, 2)
    assert np.allclose(p[:, :, 0], p[0, :, 0][None, :])


@pytest.mark.parametrize("rotation", [0.0, 30.0, 137.0, -75.0])
def test_rotation_turns_the_whole_bench(rotation):
    plain = generate(BASE)
    rot = generate(replace(BASE, rotation_deg=rotation))
    back = to_pattern_frame(xy(rot), rotation)
    assert np.allclose(back, xy(plain), atol=1e-5)
    fence_back = to_pattern_frame(np.array(rot.geofence), rotation)
    assert np.allclose(fence_back, np.array(plain.geofence), atol=1e-5)
    for a, b in zip(plain.rigs, rot.rigs):
        d = math.degrees(b.start.heading - a.start.heading) - rotation
        assert abs((d + 180) % 360 - 180) < 1e-6
    # the headings along the rows stay on the grid
    assert rot.settings.grid_index(rotation) is not None
    assert rot.settings.grid_index(rotation + 180.0) is not None


def test_jitter_is_bounded_and_seeded():
    plain = xy(generate(BASE))
    a = xy(generate(replace(BASE, jitter=0.7, seed=3)))
    b = xy(generate(replace(BASE, jitter=0.7, seed=3)))
    c = xy(generate(replace(BASE, jitter=0.7, seed=4)))
    # the fence follows the jittered holes, so compare relative to the first hole's nominal place
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.abs(a - plain).max() <= 0.7 + 1e-9
    assert np.abs(a - plain).max() > 0.05


@settings(max_examples=25, deadline=None)
@given(x_min=st.floats(3.0, 30.0), x_max=st.floats(35.0, 60.0), y_min=st.floats(16.0, 30.0),
       y_max=st.floats(16.0, 30.0), rotation=st.floats(-180.0, 180.0), jitter=st.floats(0.0, 1.0),
       seed=st.integers(0, 1000))
def test_margins_are_respected(x_min, x_max, y_min, y_max, rotation, jitter, seed):
    m = Margins(x_min, x_max, y_min, y_max)
    inst = generate(replace(BASE, margins=m, rotation_deg=rotation, jitter=jitter, seed=seed))
    holes = to_pattern_frame(xy(inst), rotation)
    fence = to_pattern_frame(np.array(inst.geofence), rotation)
    assert holes[:, 0].min() - fence[:, 0].min() == pytest.approx(x_min, abs=1e-4)
    assert fence[:, 0].max() - holes[:, 0].max() == pytest.approx(x_max, abs=1e-4)
    assert holes[:, 1].min() - fence[:, 1].min() == pytest.approx(y_min, abs=1e-4)
    assert fence[:, 1].max() - holes[:, 1].max() == pytest.approx(y_max, abs=1e-4)
    _assert_rigs_well_placed(inst)


def _assert_rigs_well_placed(inst):
    """Start/park footprints inside the fence, disjoint, clear of obstacles and of every pile."""
    fence = inst.geofence_polygon()
    polys = []
    for r in inst.rigs:
        m = inst.model_of(r.id)
        for pose in (r.start, r.park):
            polys.append(footprint_polygons(np.array([pose.x]), np.array([pose.y]), np.array([pose.heading]), m)[0])
    polys = np.array(polys)
    assert shapely.contains(fence, polys).all()
    inter = shapely.intersects(polys[:, None], polys[None, :])
    assert not inter[~np.eye(len(polys), dtype=bool)].any()
    holes = shapely.points(xy(inst))
    pile = max(inst.models[r.model].pile_radius for r in inst.rigs)
    assert shapely.distance(polys[:, None], holes[None, :]).min() > pile
    for ob in inst.obstacle_polygons():
        assert not shapely.intersects(ob, polys).any()


def test_rigs_start_near_their_rows():
    inst = generate(replace(BASE, holes_per_row=(6,) * 6, rigs=3))
    ys = [r.start.y for r in inst.rigs]
    assert ys == sorted(ys)  # R1 by the first rows, R3 by the last
    assert ys[0] < 14.0 < ys[1] < 56.0 < ys[2]
    holes_x = xy(inst)[:, 0].max()
    assert all(r.start.x > holes_x and r.park.x > holes_x for r in inst.rigs)


def test_subsets_keep_ids_and_coordinates():
    full = generate(replace(BASE, holes_per_row=(4, 3, 4)))
    rows = generate(replace(BASE, holes_per_row=(4, 3, 4), subset_rows=(1, 3)))
    ids = generate(replace(BASE, holes_per_row=(4, 3, 4), subset_ids=("T002", "T005", "T011")))
    by_id = {t.id: (t.x, t.y) for t in full.targets}
    assert [t.id for t in rows.targets] == ["T001", "T002", "T003", "T004", "T008", "T009", "T010", "T011"]
    assert all(by_id[t.id] == (t.x, t.y) for t in rows.targets)
    assert [t.id for t in ids.targets] == ["T002", "T005", "T011"]
    assert all(by_id[t.id] == (t.x, t.y) for t in ids.targets)


def test_obstacle_drops_holes_and_keeps_rigs_clear():
    ob = ((20.0, -5.0), (40.0, -5.0), (40.0, 5.0), (20.0, 5.0))  # covers T003 (32, 0)
    inst = generate(replace(BASE, obstacles=(ob,)))
    assert "T003" not in {t.id for t in inst.targets}
    assert len(inst.targets) == 14
    assert len(inst.obstacles) == 1
    _assert_rigs_well_placed(inst)


def test_rules_pass_through_and_are_validated():
    inst = generate(replace(BASE, rules={"drill_last": ["T015"], "forbid": {"R2": ["T001"]}}))
    assert inst.rules.drill_last == ("T015",)
    with pytest.raises(InputError, match="unknown target"):
        generate(replace(BASE, rules={"drill_last": ["T999"]}))


def test_model_cycle():
    inst = generate(replace(BASE, rigs=3, models=("pitviper-311", "pitviper-271")))
    assert [r.model for r in inst.rigs] == ["pitviper-311", "pitviper-271", "pitviper-311"]


def test_description_records_parameters_exactly():
    p = replace(BASE, jitter=0.4, seed=9, rotation_deg=12.5, purpose="for a test",
                obstacles=(((70.0, 30.0), (80.0, 30.0), (80.0, 36.0)),))
    inst = generate(p)
    assert inst.description.startswith("for a test.")
    assert params_from_description(inst.description) == p
    again = regenerate(inst)
    assert again.to_json() == inst.to_json()


@pytest.mark.parametrize("change, key", [
    (dict(margins=Margins(16.0, 20.0, 17.0, 17.0)), "margins.x_max"),
    (dict(rigs=9, holes_per_row=(3,)), "rigs"),
    (dict(models=("no-such-rig",)), "models[0]"),
    (dict(subset_rows=(7,)), "subset_rows"),
    (dict(subset_ids=("T999",)), "subset_ids"),
    (dict(pattern="hexagonal"), "pattern"),
])
def test_impossible_parameters_name_the_key(change, key):
    with pytest.raises(InputError) as err:
        generate(replace(BASE, **change))
    assert any(p.path == key for p in err.value.problems), str(err.value)


def test_params_from_json_reports_every_problem():
    with pytest.raises(InputError) as err:
        params_from_json({"name": "x", "holes_per_row": [3, "four"], "spacing": -1, "colour": "red",
                          "margins": {"x_min": "wide", "up": 3}})
    paths = {p.path for p in err.value.problems}
    assert {"holes_per_row[1]", "spacing", "colour", "margins.x_min", "margins.up"} <= paths


def test_params_json_round_trip():
    p = replace(BASE, subset_rows=(1, 2), margins=Margins(1.0, 50.0, 20.0, 21.0), rules={"drill_last": ["T001"]})
    assert params_from_json(p.to_json()) == p


def test_description_without_parameters_is_an_input_error():
    with pytest.raises(InputError, match="not made by dp3 generate"):
        params_from_description("hand-made bench")
