"""GeoJSON: the geofence and obstacles of a bench in, a plan out.

Coordinates are those of the bench's local mine grid, ``x`` = easting and
``y`` = northing in metres, the same grid as the holes; they are not WGS84
longitude / latitude. RFC 7946 allows such other coordinate systems by
agreement between the parties and has no ``crs`` member, so none is written
and one in an input is ignored: GIS tools (QGIS, ...) read the files and are
told the mine grid's coordinate system when the layer is added.

**Reading a site** (:func:`read_site`): the file is a FeatureCollection, a
Feature or a bare geometry; every Polygon, and every part of a MultiPolygon,
is a candidate (other geometry types are skipped). Convention:

- the geofence is the polygon of the feature with property ``"role":
  "geofence"`` (there must be exactly one such polygon), else the polygon with
  the largest area;
- obstacles are the holes (interior rings) of the geofence polygon, every
  polygon of a feature with ``"role": "obstacle"``, and every other polygon
  without a role; holes inside an obstacle polygon are filled (an instance's
  obstacles are simple polygons, and a pocket inside an obstacle is
  unreachable anyway);
- ``"role": "ignore"`` skips a feature; any other role is an error.

**Writing a plan** (:func:`plan_geojson`): a FeatureCollection of LineStrings,
one per stretch of a move in one gear (a move is split where the gear changes),
with properties ``kind="path"``, ``rig``, ``leg`` (index of the move among the
rig's legs), ``part``, ``from``, ``to``, ``gear`` (1 forward, -1 reverse),
``t_start``, ``t_end`` (s); Points for the holes with ``kind="hole"``,
``hole``, ``depth`` and the per-hole schedule of :mod:`dp3_cp.io.schedule`;
and the geofence and obstacles as Polygons with ``kind`` and ``role``, so that
the file reads back as a site. Polygon exteriors are counter-clockwise, as RFC
7946 asks. The parsing and the shapes are plain JSON and shapely; the key-path
reporting reuses :class:`dp3_cp.validate.Reader`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon, mapping
from shapely.geometry.polygon import orient
from shapely.validation import explain_validity

from ..errors import InputError, Problem
from ..instance import Instance
from ..plan import G, Move, Plan, X, Y, T
from ..validate import Reader, describe, key_path, read_json, write_json
from .schedule import schedule_rows

Ring = tuple[tuple[float, float], ...]
ROLES = ("geofence", "obstacle", "ignore")


@dataclass(frozen=True)
class Site:
    """A bench's geofence and obstacles (m, mine grid), with where each came from in the file."""

    geofence: Ring
    obstacles: tuple[Ring, ...] = ()
    geofence_where: str = ""
    obstacles_where: tuple[str, ...] = field(default=())
    file: str = ""

    def shifted(self, dx: float, dy: float, *, digits: int = 9) -> "Site":
        """The site moved by (dx, dy) metres, coordinates rounded to ``digits`` decimals."""
        def mv(r: Ring) -> Ring:
            return tuple((round(x + dx, digits), round(y + dy, digits)) for x, y in r)
        return Site(mv(self.geofence), tuple(mv(o) for o in self.obstacles), self.geofence_where,
                    self.obstacles_where, self.file)


@dataclass
class _Candidate:
    shell: Ring
    holes: list[tuple[Ring, str]]
    role: str | None
    where: str  #: key path of the polygon's coordinates


def _ring(r: Reader, value: Any, path: str) -> Ring | None:
    pts = r.list(value, path)
    if pts is None:
        return None
    out: list[tuple[float, float]] = []
    for k, p in enumerate(pts):
        q = key_path(path, k)
        if not isinstance(p, list) or len(p) < 2:
            r.problem(q, f"expected a position [x, y] or [x, y, z], got {describe(p)}")
            return None
        x = r.number(p[0], key_path(q, 0))
        y = r.number(p[1], key_path(q, 1))
        if x is None or y is None:
            return None
        out.append((x, y))
    if len(out) > 1 and out[0] == out[-1]:
        out = out[:-1]
    if len(out) < 3:
        r.problem(path, f"expected a ring of at least 3 distinct positions, got {len(out)}")
        return None
    poly = Polygon(out)
    if not poly.is_valid or not shapely.is_simple(poly.exterior) or poly.area <= 0:
        r.problem(path, f"expected a simple ring with positive area, got one that is not: {explain_validity(poly)}")
        return None
    return tuple(out)


def _polygon(r: Reader, coords: Any, path: str, role: str | None) -> _Candidate | None:
    rings = r.list(coords, path)
    if rings is None:
        return None
    if not rings:
        r.problem(path, "expected at least one ring (the exterior), got none")
        return None
    shell = _ring(r, rings[0], key_path(path, 0))
    holes = [(h, key_path(path, k)) for k, h in
             ((k, _ring(r, rings[k], key_path(path, k))) for k in range(1, len(rings))) if h is not None]
    return None if shell is None else _Candidate(shell, holes, role, path)


def _geometry(r: Reader, geom: Any, path: str, role: str | None, out: list[_Candidate]) -> None:
    g = r.object(geom, path)
    if g is None:
        return
    gtype = r.string(r.get(g, "type", path), key_path(path, "type"))
    if gtype == "Polygon":
        c = _polygon(r, r.get(g, "coordinates", path), key_path(path, "coordinates"), role)
        if c is not None:
            out.append(c)
    elif gtype == "MultiPolygon":
        cp = key_path(path, "coordinates")
        for k, poly in enumerate(r.list(r.get(g, "coordinates", path), cp) or []):
            c = _polygon(r, poly, key_path(cp, k), role)
            if c is not None:
                out.append(c)
    elif gtype == "GeometryCollection":
        gp = key_path(path, "geometries")
        for k, sub in enumerate(r.list(r.get(g, "geometries", path), gp) or []):
            _geometry(r, sub, key_path(gp, k), role, out)
    elif gtype in ("Point", "MultiPoint", "LineString", "MultiLineString"):
        if role in ("geofence", "obstacle"):
            r.problem(key_path(path, "type"), f"expected a Polygon or MultiPolygon for role {role!r}, got {gtype}")
    elif gtype is not None:
        r.problem(key_path(path, "type"), f"expected a GeoJSON geometry type (Polygon, MultiPolygon, ...), "
                                          f"got {describe(gtype)}")


def _feature(r: Reader, feat: Any, path: str, out: list[_Candidate]) -> None:
    f = r.object(feat, path)
    if f is None:
        return
    props = r.get(f, "properties", path, required=False)
    role: str | None = None
    if isinstance(props, dict) and "role" in props:
        role = r.string(props["role"], key_path(key_path(path, "properties"), "role"))
        if role is not None and role not in ROLES:
            r.problem(key_path(key_path(path, "properties"), "role"),
                      f"expected one of {', '.join(ROLES)}, got {describe(role)}")
            return
    elif Reader.present(props) and props is not None and not isinstance(props, dict):
        r.problem(key_path(path, "properties"), f"expected an object or null, got {describe(props)}")
    if role == "ignore":
        return
    geom = r.get(f, "geometry", path)
    if geom is None:  # a Feature with a null geometry is legal GeoJSON: nothing to take
        return
    _geometry(r, geom, key_path(path, "geometry"), role, out)


def parse_site(doc: Any, file: str) -> Site:
    """The geofence and obstacles of a parsed GeoJSON document (see the module docstring)."""
    r = Reader(file)
    top = r.object(doc, "(top level)")
    r.raise_if_problems()
    assert top is not None
    kind = r.string(r.get(top, "type", ""), "type")
    cands: list[_Candidate] = []
    if kind == "FeatureCollection":
        for k, f in enumerate(r.list(r.get(top, "features", ""), "features") or []):
            _feature(r, f, f"features[{k}]", cands)
    elif kind == "Feature":
        _feature(r, top, "", cands)
    elif kind is not None:
        _geometry(r, top, "", None, cands)
    r.raise_if_problems()
    if not cands:
        raise InputError(Problem(file, "", "expected at least one Polygon or MultiPolygon (the geofence), got none"))
    marked = [c for c in cands if c.role == "geofence"]
    if len(marked) > 1:
        raise InputError(Problem(file, marked[1].where, f"expected one polygon with role 'geofence', got "
                                                        f"{len(marked)} (also {marked[0].where})"))
    fence = marked[0] if marked else max(cands, key=lambda c: Polygon(c.shell).area)
    obstacles: list[Ring] = [h for h, _ in fence.holes]
    where: list[str] = [w for _, w in fence.holes]
    for c in cands:
        if c is not fence:
            obstacles.append(c.shell)
            where.append(key_path(c.where, 0))
    return Site(fence.shell, tuple(obstacles), key_path(fence.where, 0), tuple(where), file)


def read_site(path: str | Path) -> Site:
    """The geofence and obstacles of a GeoJSON file."""
    return parse_site(read_json(path), Path(path).name)


# ---------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------

def _rounded(geom: dict, digits: int = 6) -> dict:
    """A GeoJSON geometry mapping with coordinates as lists rounded to ``digits`` decimals (mm and below)."""
    def rnd(c: Any) -> Any:
        if isinstance(c, (tuple, list)) and c and isinstance(c[0], (int, float)):
            return [round(float(v), digits) for v in c]
        return [rnd(v) for v in c]
    return {"type": geom["type"], "coordinates": rnd(geom["coordinates"])}


def _polygon_feature(ring: Ring, role: str, index: int | None, dx: float, dy: float) -> dict:
    poly = orient(Polygon([(x + dx, y + dy) for x, y in ring]), sign=1.0)
    props: dict[str, Any] = {"kind": role, "role": role}
    if index is not None:
        props["index"] = index
    return {"type": "Feature", "properties": props, "geometry": _rounded(mapping(poly))}


def gear_runs(path: np.ndarray) -> list[tuple[int, int, int]]:
    """(first, last, gear) sample index ranges of a path array, one per stretch in one gear.

    The gear of sample i applies to the stretch i -> i+1, so the run ``(a, b, g)``
    covers samples a..b inclusive and the next run starts at b.
    """
    n = len(path)
    if n < 2:
        return []
    gears = path[:-1, G]
    cut = np.flatnonzero(gears[1:] != gears[:-1]) + 1  # stretch indices where the gear changes
    starts = np.concatenate(([0], cut))
    ends = np.concatenate((cut, [n - 1]))
    return [(int(a), int(b), int(gears[a])) for a, b in zip(starts, ends)]


def plan_geojson(instance: Instance, plan: Plan, *, origin: tuple[float, float] | None = None,
                 include_site: bool = True) -> dict:
    """A GeoJSON FeatureCollection of a plan (see the module docstring); ``origin`` (default: the
    instance's own, else none) is added to every coordinate."""
    dx, dy = origin if origin is not None else (instance.origin or (0.0, 0.0))
    features: list[dict] = []
    if include_site:
        features.append(_polygon_feature(instance.geofence, "geofence", None, dx, dy))
        features += [_polygon_feature(o, "obstacle", k, dx, dy) for k, o in enumerate(instance.obstacles)]
    for rp in plan.rigs:
        for j, leg in enumerate(rp.legs):
            if not isinstance(leg, Move):
                continue
            for part, (a, b, gear) in enumerate(gear_runs(leg.path)):
                xy = leg.path[a:b + 1, [X, Y]]
                keep = np.ones(len(xy), dtype=bool)
                keep[1:] = np.any(np.abs(np.diff(xy, axis=0)) > 1e-9, axis=1)
                xy = xy[keep]
                if len(xy) < 2:  # a stretch spent standing (a wait or a gear change): no line to draw
                    continue
                coords = [[round(float(x) + dx, 6), round(float(y) + dy, 6)] for x, y in xy]
                features.append({
                    "type": "Feature",
                    "properties": {"kind": "path", "rig": rp.id, "leg": j, "part": part, "from": leg.origin,
                                   "to": leg.dest, "gear": gear, "t_start": round(float(leg.path[a, T]), 6),
                                   "t_end": round(float(leg.path[b, T]), 6)},
                    "geometry": {"type": "LineString", "coordinates": coords},
                })
    for row in schedule_rows(instance, plan, (dx, dy)):
        t = instance.target(row["hole"])
        props: dict[str, Any] = {"kind": "hole", "depth": t.depth}
        props.update(row)
        features.append({"type": "Feature", "properties": props,
                         "geometry": {"type": "Point", "coordinates": [t.x + dx, t.y + dy]}})
    return {"type": "FeatureCollection", "features": features}


def write_plan_geojson(instance: Instance, plan: Plan, path: str | Path, *, overwrite: bool = False,
                       origin: tuple[float, float] | None = None, include_site: bool = True) -> Path:
    """Write :func:`plan_geojson` to ``path``; refuses to replace a file unless ``overwrite``."""
    write_json(plan_geojson(instance, plan, origin=origin, include_site=include_site), path, overwrite=overwrite,
               indent=None)
    return Path(path)


def site_geojson(geofence: Ring, obstacles: Sequence[Ring] = ()) -> dict:
    """A FeatureCollection of a geofence and obstacles with their roles (reads back with :func:`parse_site`)."""
    features = [_polygon_feature(geofence, "geofence", None, 0.0, 0.0)]
    features += [_polygon_feature(o, "obstacle", k, 0.0, 0.0) for k, o in enumerate(obstacles)]
    return {"type": "FeatureCollection", "features": features}
