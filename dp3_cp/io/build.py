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
is recorded in the instance's description, and ``dp3 export --origin X0,Y0``
adds it back.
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


def build_instance(holes: Sequence[Hole], holes_file: str, site: Site, fleet: FleetDoc, *, name: str,
                   origin: str | tuple[float, float] = "none", source_note: str = "",
                   settings: Settings | None = None) -> Instance:
    """A validated Instance from holes (mine grid), a site and a fleet; see the module docstring.

    ``holes_file`` and ``source_note`` (e.g. ``"IREDES, axis order ne"``) go into
    the description, with the origin shift. Raises InputError naming the file at fault.
    """
    x0, y0 = resolve_origin(parse_origin(origin) if isinstance(origin, str) else origin, site)
    local = site.shifted(-x0, -y0, digits=DIGITS)
    note = f" ({source_note})" if source_note else ""
    desc = (f"Imported with dp3 import from {holes_file}{note}, geofence {site.file or '-'}, "
            f"fleet {fleet.file or '-'}. ")
    if x0 or y0:
        desc += (f"Local grid: x = easting - {fmt_m(x0)}, y = northing - {fmt_m(y0)} (m); "
                 f"dp3 export --origin {fmt_m(x0)},{fmt_m(y0)} restores mine coordinates.")
    else:
        desc += "Coordinates: the mine grid of the files (x = easting, y = northing, m)."
    doc: dict[str, Any] = {
        "format": INSTANCE_FORMAT,
        "name": name,
        "description": desc,
        "geofence": [list(p) for p in local.geofence],
        "obstacles": [[list(p) for p in o] for o in local.obstacles],
        "targets": [{"id": h.id, "x": round(h.x - x0, DIGITS), "y": round(h.y - y0, DIGITS),
                     "depth": round(h.depth, DIGITS)} for h in holes],
        "rigs": _rigs_shifted(fleet.rigs, -x0, -y0),
        "models": fleet.models,
        "settings": (settings or Settings()).to_json(),
    }
    doc_file = f"{name}.json"
    try:
        inst = parse_instance(doc, doc_file, instance_file=fleet.path or None)
    except InputError as exc:
        raise _reattribute(exc, doc_file, holes, holes_file, site, fleet) from None
    return replace(inst, source="")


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


def instance_holes(instance: Instance, origin: tuple[float, float] = (0.0, 0.0)) -> list[Hole]:
    """The targets of an instance as holes, ``origin`` (m) added back (no elevation)."""
    dx, dy = origin
    return [Hole(t.id, t.x + dx, t.y + dy, None, t.depth, f"targets[{k}]") for k, t in enumerate(instance.targets)]

