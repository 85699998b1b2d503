"""Assembling a ``dp3-instance/1`` bench from a mine's files: holes, a site and a fleet.

The importer does not validate anything twice: it builds the instance document
from the holes (IREDES or collar CSV), the site (GeoJSON geofence and
obstacles) and the fleet file, and lets :func:`dp3_cp.instance.parse_instance`
validate it. A problem found there is reported against the file it came from,
with its key path there (``fleet.json: rigs[0].start.x: ...``), or its place
in the drill plan (``plan.xml: DrillPlan/Hole[3]: ...``).

**Local origin.** Mine grids have coordinates of millions of metres. With
``origin="auto"`` every coordinate (holes, geofence, obstacles, rig poses) is
shifted so that the south-west corner of the geofence's bounding box, rounded
down to whole hundreds of metres, becomes (0, 0); ``origin=(x0, y0)`` uses a
given origin, ``"none"`` (the default) keeps the files' coordinates. The shift
is kept as the instance's ``origin`` (FORMATS.md) and stated in its
description; every ``dp3 export`` adds it back by default.

**What else is decided here** (each stated in the import log, ``notes``):
holes marked drilled are left out; with no boundary file the geofence is made
from the collars (:mod:`dp3_cp.io.fence`); the heading grid is turned to the
pattern's rows (:mod:`dp3_cp.io.pattern`); a boundary that leaves holes
outside is an error naming them.
"""
from __future__ import annotations

import math
import re
from dataclasses import replace
from typing import Any, Sequence

import numpy as np
import shapely

from ..errors import InputError, Problem
from ..instance import INSTANCE_FORMAT, Instance, Settings, parse_instance
from ..validate import describe
from . import fence, pattern
from .fleet import FleetDoc
from .geojson import Site
from .holes import Hole

ORIGIN_STEP = 100.0  #: m; ``origin="auto"`` rounds the origin down to a multiple of this
DIGITS = 9  #: shifted coordinates are rounded to this many decimals (nm), dropping float noise


def fmt_m(v: float) -> str:
    """A length in plain decimal notation (no exponent), trailing zeros dropped: 7012400, 0.25."""
    text = f"{v:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def parse_origin(text: str | tuple[float, float] | None) -> str | tuple[float, float]:
    """``"auto"``, ``"none"`` or ``"X,Y"`` (m) -> ``"auto"``, ``"none"`` or ``(x, y)``; InputError otherwise."""
    if text is None:
        return "none"
    if isinstance(text, tuple):
        return (float(text[0]), float(text[1]))
    t = text.strip().lower()
    if t in ("auto", "none"):
        return t
    parts = [p.strip() for p in t.split(",")]
    try:
        if len(parts) == 2:
            x, y = float(parts[0]), float(parts[1])
            if math.isfinite(x) and math.isfinite(y):
                return (x, y)
    except ValueError:
        pass
    raise InputError(Problem("", "--origin", f"expected auto, none or X,Y in metres, got {describe(text)}"))


def resolve_origin(origin: str | tuple[float, float], site: Site) -> tuple[float, float]:
    """The (x0, y0) to subtract from every coordinate (m)."""
    if origin == "none":
        return (0.0, 0.0)
    if origin == "auto":
        xs, ys = zip(*site.geofence)
        return (math.floor(min(xs) / ORIGIN_STEP) * ORIGIN_STEP, math.floor(min(ys) / ORIGIN_STEP) * ORIGIN_STEP)
    assert isinstance(origin, tuple)
    return origin


def _shift_pose(pose: Any, dx: float, dy: float) -> Any:
    """A rig pose object with x, y shifted, where they are numbers (else left for the validator)."""
    if not isinstance(pose, dict):
        return pose
    out = dict(pose)
    for key, d in (("x", dx), ("y", dy)):
        v = out.get(key)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out[key] = round(v + d, DIGITS)
    return out


def _rigs_shifted(rigs: list[Any], dx: float, dy: float) -> list[Any]:
    if dx == 0.0 and dy == 0.0:
        return rigs
    out = []
    for rg in rigs:
        if isinstance(rg, dict):
            rg = dict(rg)
            for key in ("start", "park"):
                if key in rg:
                    rg[key] = _shift_pose(rg[key], dx, dy)
        out.append(rg)
    return out


_INDEXED = re.compile(r"^(targets|obstacles)\[(\d+)\](.*)$")


def _reattribute(exc: InputError, doc_file: str, holes: Sequence[Hole], holes_file: str, site: Site,
                 fleet: FleetDoc) -> InputError:
    """The problems of the assembled document, each moved to the file (and place) it came from."""
    out: list[Problem] = []
    for p in exc.problems:
        if p.file != doc_file:  # a model file found on the search path names itself
            out.append(p)
            continue
        path = p.path
        m = _INDEXED.match(path)
        if path.startswith(("rigs", "models")):
            out.append(Problem(fleet.file, path, p.message))
        elif path.startswith("geofence"):
            out.append(Problem(site.file, site.geofence_where + path[len("geofence"):], p.message))
        elif m and m.group(1) == "obstacles" and int(m.group(2)) < len(site.obstacles_where):
            out.append(Problem(site.file, site.obstacles_where[int(m.group(2))] + m.group(3), p.message))
        elif m and m.group(1) == "targets" and int(m.group(2)) < len(holes):
            hole = holes[int(m.group(2))]
            rest = m.group(3).lstrip(".")
            out.append(Problem(holes_file, hole.where, f"{rest}: {p.message}" if rest else p.message))
        else:
            out.append(p)
    return InputError(out)


def _target_doc(h: Hole, x0: float, y0: float) -> dict[str, Any]:
    """The ``targets[]`` entry of a hole, shifted by the origin; optional facts only where known."""
    t: dict[str, Any] = {"id": h.id, "x": round(h.x - x0, DIGITS), "y": round(h.y - y0, DIGITS)}
    if h.depth is not None:
        t["depth"] = round(h.depth, DIGITS)
    for key, value in (("diameter_mm", h.diameter_mm), ("type", h.type), ("status", h.status),
                       ("elevation", h.z), ("dip_deg", h.dip_deg), ("bearing_deg", h.bearing_deg)):
        if value is not None:
            t[key] = value
    return t


def _few(ids: Sequence[str], n: int = 10) -> str:
    return ", ".join(ids[:n]) + (f", ... ({len(ids)} in all)" if len(ids) > n else "")


def _parse(doc: dict, name: str, holes: Sequence[Hole], holes_file: str, site: Site, fleet: FleetDoc) -> Instance:
    doc_file = f"{name}.json"
    try:
        return parse_instance(doc, doc_file, instance_file=fleet.path or None)
    except InputError as exc:
        raise _reattribute(exc, doc_file, holes, holes_file, site, fleet) from None


def _rig_points(fleet: FleetDoc) -> list[tuple[float, float]]:
    """The start and park points of the fleet's rigs that are numbers (the validator reports the others)."""
    out = []
    for rg in fleet.rigs:
        for key in ("start", "park"):
            pose = rg.get(key) if isinstance(rg, dict) else None
            if isinstance(pose, dict) and all(isinstance(pose.get(c), (int, float)) for c in ("x", "y")):
                out.append((float(pose["x"]), float(pose["y"])))
    return out


def build_instance(holes: Sequence[Hole], holes_file: str, site: Site | None, fleet: FleetDoc, *, name: str,
                   origin: str | tuple[float, float] = "none", source_note: str = "",
                   settings: Settings | None = None, fence_margin: float | None = None, fence_hull: str = "concave",
                   heading_offset: float | str | None = "auto", notes: list[str] | None = None) -> Instance:
    """A validated Instance from holes (mine grid), a site and a fleet; see the module docstring.

    ``site=None`` makes the geofence from the collars and the rigs' start / park points
    (:func:`dp3_cp.io.fence.auto_geofence`, margin ``fence_margin`` m or derived from the rig models).
    ``heading_offset``: ``"auto"`` sets ``settings.heading_offset_deg`` from the pattern's row
    direction (:mod:`dp3_cp.io.pattern`), a number sets it, None keeps ``settings``'. Holes the file
    marks drilled are left out. What was decided is appended to ``notes`` and the description.
    Raises InputError naming the file at fault (a boundary not containing every hole included).
    """
    log: list[str] = [] if notes is None else notes
    drilled = [h.id for h in holes if h.drilled]
    holes = [h for h in holes if not h.drilled]
    if drilled:
        log.append(f"left out {len(drilled)} holes marked drilled in {holes_file}: {_few(drilled)}")
    if not holes:
        raise InputError(Problem(holes_file, "", f"every hole is marked drilled ({len(drilled)}): nothing to plan"))
    no_depth = [h.id for h in holes if h.depth is None]
    settings = settings or Settings()
    if no_depth:
        log.append(f"{len(no_depth)} holes have no length in {holes_file}: default depth "
                   f"{fmt_m(settings.default_depth)} m ({_few(no_depth, 5)})")
    fence_note = ""
    if site is None:  # provisional fence: a box around everything, to validate the fleet and get its models
        xy = [(h.x, h.y) for h in holes] + _rig_points(fleet)
        xs, ys = zip(*xy)
        box = ((min(xs) - 1e3, min(ys) - 1e3), (max(xs) + 1e3, min(ys) - 1e3), (max(xs) + 1e3, max(ys) + 1e3),
               (min(xs) - 1e3, max(ys) + 1e3))
        draft = replace(Site(box, file="(auto)"), geofence_where="geofence")
        probe = _document(holes, draft, fleet, name, (0.0, 0.0), "", settings)
        models = _parse(probe, name, holes, holes_file, draft, fleet).models.values()
        margin = fence_margin if fence_margin is not None else fence.fence_margin(models)
        ring = fence.auto_geofence(xy, margin, hull=fence_hull)
        site = Site(ring, file="(auto)", geofence_where="geofence")
        how = ("--fence-margin" if fence_margin is not None else
               "derived from the rig models: farthest footprint corner from the bit plus the turning radius")
        fence_note = (f"Geofence auto: the {fence_hull} hull of the {len(holes)} collars and the rigs' start and "
                      f"park points, buffered by {fmt_m(margin)} m ({how}), {len(ring)} vertices.")
        log.append(fence_note)
    if heading_offset == "auto":
        settings = _auto_heading(holes, settings, log)
    elif heading_offset is not None:
        settings = replace(settings, heading_offset_deg=float(heading_offset) % (360.0 / settings.headings))
        log.append(f"heading offset {settings.heading_offset_deg:g} deg (--heading-offset)")
    x0, y0 = resolve_origin(parse_origin(origin) if isinstance(origin, str) else origin, site)
    doc = _document(holes, site, fleet, name, (x0, y0), source_note, settings, holes_file)
    if fence_note:
        doc["description"] += " " + fence_note
    inst = _parse(doc, name, holes, holes_file, site, fleet)
    outside = holes_outside(inst)
    if outside:
        raise InputError(Problem(site.file, site.geofence_where, (
            f"the geofence does not contain {len(outside)} of the {len(holes)} holes: {_few(outside)}; "
            f"give a boundary around every hole, or --geofence auto")))
    return replace(inst, source="")


def _auto_heading(holes: Sequence[Hole], settings: Settings, log: list[str]) -> Settings:
    """``settings`` with the heading offset along the rows of the (largest sub-)pattern, reported in ``log``."""
    xy = [(h.x, h.y) for h in holes]
    direction, clarity = pattern.row_direction(xy)
    subs = pattern.sub_patterns(xy)
    if len(subs) > 1 and any(pattern.angle_apart(sp.direction_deg, subs[0].direction_deg, 90.0) > 2.0
                             for sp in subs[1:]):
        direction, clarity = subs[0].direction_deg, subs[0].clarity
        log.append(f"{len(subs)} sub-patterns with different row bearings: " + "; ".join(
            f"{len(sp.holes)} holes ({holes[sp.holes[0]].id}, ...) rows at bearing {pattern.compass(sp.direction_deg):g}"
            f" deg" for sp in subs) + "; the headings follow the largest (import a sub-pattern apart, with "
                                      "--heading-offset, to plan it on its own heading grid)")
    if clarity < 0.3:
        log.append(f"no clear row direction (clarity {clarity:.2f}): heading offset left at "
                   f"{settings.heading_offset_deg:g} deg")
        return settings
    offset = pattern.heading_offset(direction, settings.headings)
    log.append(f"rows run at bearing {pattern.compass(direction):g} deg (clockwise from grid north; clarity "
               f"{clarity:.2f}): heading offset {offset:g} deg, approach headings {offset:g}, "
               f"{offset + 360 / settings.headings:g}, ... CCW from east (--heading-offset DEG to override)")
    return replace(settings, heading_offset_deg=offset)


def _document(holes: Sequence[Hole], site: Site, fleet: FleetDoc, name: str, origin: tuple[float, float],
              source_note: str, settings: Settings, holes_file: str = "") -> dict[str, Any]:
    """The ``dp3-instance/1`` document of holes, a site and a fleet, shifted by ``origin``."""
    x0, y0 = origin
    local = site.shifted(-x0, -y0, digits=DIGITS)
    note = f" ({source_note})" if source_note else ""
    desc = (f"Imported with dp3 import from {holes_file}{note}, geofence {site.file or '-'}, "
            f"fleet {fleet.file or '-'}. ")
    if x0 or y0:
        desc += (f"Local grid: x = easting - {fmt_m(x0)}, y = northing - {fmt_m(y0)} (m), kept as the "
                 f"instance's origin; dp3 export restores mine coordinates.")
    else:
        desc += "Coordinates: the mine grid of the files (x = easting, y = northing, m)."
    doc: dict[str, Any] = {
        "format": INSTANCE_FORMAT,
        "name": name,
        "description": desc,
    }
    if x0 or y0:
        doc["origin"] = {"x": x0, "y": y0}
    doc.update({
        "geofence": [list(p) for p in local.geofence],
        "obstacles": [[list(p) for p in o] for o in local.obstacles],
        "targets": [_target_doc(h, x0, y0) for h in holes],
        "rigs": _rigs_shifted(fleet.rigs, -x0, -y0),
        "models": fleet.models,
        "settings": settings.to_json(),
    })
    return doc


def holes_outside(instance: Instance) -> list[str]:
    """Ids of the targets whose collar lies outside the geofence (or on its boundary)."""
    xy = np.array([(t.x, t.y) for t in instance.targets], dtype=float)
    inside = shapely.contains_xy(instance.geofence_polygon(), xy[:, 0], xy[:, 1])
    return [t.id for t, ok in zip(instance.targets, inside) if not ok]


def axis_order_hint(holes: Sequence[Hole], site: Site, axis_order: str, holes_file: str) -> None:
    """InputError when holes (mine grid) fall outside the geofence but would all be inside with the other axis order."""
    fence = shapely.Polygon(site.geofence)
    xy = np.array([(h.x, h.y) for h in holes], dtype=float)
    inside = shapely.contains_xy(fence, xy[:, 0], xy[:, 1])
    if inside.all():
        return
    swapped = shapely.contains_xy(fence, xy[:, 1], xy[:, 0])
    if swapped.all():
        other = "en" if axis_order == "ne" else "ne"
        raise InputError(Problem(holes_file, "", (
            f"{int((~inside).sum())} of {len(holes)} holes lie outside the geofence of {site.file or 'the site'} "
            f"when PointX is read as the {'northing' if axis_order == 'ne' else 'easting'} (axis order "
            f"{axis_order}); with axis order {other} all lie inside: pass --axis-order {other}")))


def instance_holes(instance: Instance, origin: tuple[float, float] | None = None) -> list[Hole]:
    """The targets of an instance as holes in the mine grid: ``origin`` (m) added back (default the
    instance's own origin, else none), with elevation, diameter, type, status, dip and bearing."""
    dx, dy = origin if origin is not None else (instance.origin or (0.0, 0.0))
    return [Hole(t.id, t.x + dx, t.y + dy, t.elevation, t.depth, f"targets[{k}]", diameter_mm=t.diameter_mm,
                 type=t.type, status=t.status, dip_deg=t.dip_deg, bearing_deg=t.bearing_deg)
            for k, t in enumerate(instance.targets)]
