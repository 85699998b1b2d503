"""GeoJSON sites: geofence by role or by area, obstacles from roles, other polygons and polygon holes."""
from __future__ import annotations

from pathlib import Path

import pytest
from shapely.geometry import Polygon

from dp3_cp.errors import InputError
from dp3_cp.io import parse_site, read_site, site_geojson

DATA = Path(__file__).resolve().parent / "data" / "io"


def messages(exc: pytest.ExceptionInfo) -> list[str]:
    return [str(p) for p in exc.value.problems]


def square(x0, y0, s):
    return [[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s], [x0, y0]]


def test_feature_collection_with_roles_points_are_skipped():
    site = read_site(DATA / "fence.geojson")
    assert site.geofence == ((0, 0), (120, 0), (120, 110), (100, 120), (0, 120))
    assert site.obstacles == (((100, 10), (108, 10), (108, 18), (100, 18)),)
    assert site.geofence_where == "features[0].geometry.coordinates[0]"
    assert site.obstacles_where == ("features[1].geometry.coordinates[0]",)


def test_multipolygon_largest_part_is_the_geofence_others_obstacles():
    site = read_site(DATA / "fence_multi.geojson")
    assert Polygon(site.geofence).area == pytest.approx(120 * 120)
    assert sorted(Polygon(o).area for o in site.obstacles) == [100.0, 100.0]
    assert site.geofence_where == "coordinates[1][0]"
    assert set(site.obstacles_where) == {"coordinates[0][0]", "coordinates[2][0]"}


def test_holes_of_the_geofence_polygon_are_obstacles():
    site = read_site(DATA / "fence_holes.geojson")
    assert Polygon(site.geofence).area == pytest.approx(120 * 120)
    assert len(site.obstacles) == 2
    assert site.obstacles_where == ("geometry.coordinates[1]", "geometry.coordinates[2]")
    assert {min(x for x, _ in o) for o in site.obstacles} == {100, 5}


def test_role_geofence_wins_over_area():
    doc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"role": "obstacle"},
         "geometry": {"type": "Polygon", "coordinates": [square(0, 0, 500)]}},
        {"type": "Feature", "properties": {"role": "geofence"},
         "geometry": {"type": "Polygon", "coordinates": [square(0, 0, 100)]}},
        {"type": "Feature", "properties": {"role": "ignore"},
         "geometry": {"type": "Polygon", "coordinates": [square(10, 10, 5)]}},
    ]}
    site = parse_site(doc, "s.geojson")
    assert Polygon(site.geofence).area == pytest.approx(100 * 100)
    assert [Polygon(o).area for o in site.obstacles] == [pytest.approx(500 * 500)]


def test_bare_polygon_and_three_d_positions():
    site = parse_site({"type": "Polygon", "coordinates": [[[0, 0, 5], [10, 0, 5], [10, 10, 6], [0, 0, 5]]]}, "s")
    assert site.geofence == ((0, 0), (10, 0), (10, 10))
    assert site.obstacles == ()


def test_written_site_reads_back():
    fence = ((0.0, 0.0), (50.0, 0.0), (50.0, 40.0), (0.0, 40.0))
    obst = (((10.0, 10.0), (12.0, 10.0), (12.0, 12.0)),)
    site = parse_site(site_geojson(fence, obst), "s.geojson")
    assert Polygon(site.geofence).equals(Polygon(fence))
    assert len(site.obstacles) == 1 and Polygon(site.obstacles[0]).equals(Polygon(obst[0]))


@pytest.mark.parametrize("doc, expected", [
    ({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"role": "geofence"},
         "geometry": {"type": "Polygon", "coordinates": [square(0, 0, 10)]}},
        {"type": "Feature", "properties": {"role": "geofence"},
         "geometry": {"type": "Polygon", "coordinates": [square(0, 0, 20)]}}]},
     "s.geojson: features[1].geometry.coordinates: expected one polygon with role 'geofence', got 2 "
     "(also features[0].geometry.coordinates)"),
    ({"type": "Feature", "properties": {"role": "fence"}, "geometry": None},
     's.geojson: properties.role: expected one of geofence, obstacle, ignore, got "fence"'),
    ({"type": "Feature", "properties": {"role": "geofence"}, "geometry": {"type": "Point", "coordinates": [1, 2]}},
     "s.geojson: geometry.type: expected a Polygon or MultiPolygon for role 'geofence', got Point"),
    ({"type": "FeatureCollection", "features": []},
     "s.geojson: expected at least one Polygon or MultiPolygon (the geofence), got none"),
    ({"type": "Polygon", "coordinates": [[[0, 0], [10, "a"], [10, 10], [0, 0]]]},
     's.geojson: coordinates[0][1][1]: expected a number, got "a"'),
    ({"type": "Polygon", "coordinates": [[[0, 0], [10, 10], [10, 0], [0, 10], [0, 0]]]},
     "s.geojson: coordinates[0]: expected a simple ring with positive area, got one that is not: "
     "Self-intersection[5 5]"),
    ({"type": "Polygon", "coordinates": [[[0, 0], [1, 1], [0, 0]]]},
     "s.geojson: coordinates[0]: expected a ring of at least 3 distinct positions, got 2"),
    ({"type": "Circle", "coordinates": []},
     's.geojson: type: expected a GeoJSON geometry type (Polygon, MultiPolygon, ...), got "Circle"'),
    ([1, 2], "s.geojson: (top level): expected an object, got a list of 2"),
])
def test_bad_sites_name_the_key_path(doc, expected):
    with pytest.raises(InputError) as exc:
        parse_site(doc, "s.geojson")
    assert messages(exc) == [expected]


def test_not_json_is_an_input_error(tmp_path):
    bad = tmp_path / "f.geojson"
    bad.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        read_site(bad)
