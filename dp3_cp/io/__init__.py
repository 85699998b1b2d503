"""Import real drill plans and export plans: IREDES XML, collar CSV, GeoJSON, fleet files, schedules.

- :func:`import_iredes` / :func:`import_collars`: a drill plan, a GeoJSON
  geofence and a fleet file -> a validated :class:`~dp3_cp.instance.Instance`;
- :func:`write_iredes` / :func:`write_collars`: holes (e.g. an instance's,
  via :func:`instance_holes`) -> IREDES XML / collar CSV;
- :func:`write_schedule_csv` / :func:`write_plan_geojson`: a plan -> per-hole
  schedule CSV / GeoJSON for GIS tools.

Every writer refuses to replace an existing file unless ``overwrite=True``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

from ..instance import Instance, Settings
from .build import axis_order_hint, build_instance, fmt_m, holes_outside, instance_holes, parse_origin, resolve_origin
from .collars import COLUMNS, parse_collars, parse_column_map, read_collars, write_collars
from .fence import auto_geofence, boundary_str, fence_margin, read_boundary
from .fleet import FleetDoc, parse_fleet, read_fleet
from .geojson import Site, parse_site, plan_geojson, read_site, site_geojson, write_plan_geojson
from .holes import Hole
from .iredes import AXIS_ORDERS, DEFAULT_AXIS_ORDER, checksum_ok, iredes_checksum, parse_iredes, read_iredes, write_iredes
from .schedule import (SCHEDULE_COLUMNS, check_plan_matches, drill_orders, schedule_csv, schedule_rows,
                       write_schedule_csv)


def _site(geofence: str | Path, notes: list[str] | None) -> Site | None:
    """None for ``"auto"`` (the geofence is made from the collars), else the boundary file read."""
    return None if str(geofence).lower() == "auto" else read_boundary(geofence, notes)


def import_iredes(plan: str | Path, geofence: str | Path, fleet: str | Path, *, name: str | None = None,
                  axis_order: str = DEFAULT_AXIS_ORDER, id_field: str = "HoleId",
                  origin: str | tuple[float, float] = "none", settings: Settings | None = None,
                  fence_margin: float | None = None, fence_hull: str = "concave",
                  heading_offset: float | str | None = "auto", notes: list[str] | None = None) -> Instance:
    """An instance from an IREDES drill plan, a boundary (GeoJSON, DXF, Surpac .str, or ``"auto"``) and a
    fleet file (see :mod:`dp3_cp.io.iredes` and :func:`build_instance`)."""
    holes = read_iredes(plan, axis_order=axis_order, id_field=id_field)
    if notes is not None:
        ok = checksum_ok(Path(plan).read_bytes().decode("utf-8", errors="replace"))
        if ok is not None:
            notes.append(f"{Path(plan).name}: IREDES checksum " + ("ok" if ok else
                         "does not match the file (edited after it was written?); the holes are read anyway"))
    site = _site(geofence, notes)
    fleet_doc = read_fleet(fleet)
    if site is not None:
        axis_order_hint(holes, site, axis_order, Path(plan).name)
    return build_instance(holes, Path(plan).name, site, fleet_doc, name=name or Path(plan).stem, origin=origin,
                          source_note=f"IREDES, axis order {axis_order}", settings=settings,
                          fence_margin=fence_margin, fence_hull=fence_hull, heading_offset=heading_offset,
                          notes=notes)


def import_collars(collars: str | Path, geofence: str | Path, fleet: str | Path, *, name: str | None = None,
                   columns: Mapping[str, str] | None = None, origin: str | tuple[float, float] = "none",
                   settings: Settings | None = None, fence_margin: float | None = None,
                   fence_hull: str = "concave", heading_offset: float | str | None = "auto",
                   notes: list[str] | None = None) -> Instance:
    """An instance from a collar CSV, a boundary (or ``"auto"``) and a fleet file (see :mod:`dp3_cp.io.collars`)."""
    holes = read_collars(collars, columns=columns, notes=notes)
    site = _site(geofence, notes)
    fleet_doc = read_fleet(fleet)
    return build_instance(holes, Path(collars).name, site, fleet_doc, name=name or Path(collars).stem,
                          origin=origin, source_note="collar CSV", settings=settings, fence_margin=fence_margin,
                          fence_hull=fence_hull, heading_offset=heading_offset, notes=notes)


__all__ = [
    "AXIS_ORDERS", "COLUMNS", "checksum_ok", "iredes_checksum", "auto_geofence", "boundary_str", "fence_margin", "read_boundary", "DEFAULT_AXIS_ORDER", "SCHEDULE_COLUMNS", "FleetDoc", "Hole", "Site",
    "axis_order_hint", "build_instance", "check_plan_matches", "drill_orders", "fmt_m", "holes_outside", "import_collars",
    "import_iredes", "instance_holes", "parse_collars", "parse_column_map", "parse_fleet", "parse_iredes",
    "parse_origin", "parse_site", "plan_geojson", "read_collars", "read_fleet", "read_iredes", "read_site",
    "resolve_origin", "schedule_csv", "schedule_rows", "site_geojson", "write_collars", "write_iredes",
    "write_plan_geojson", "write_schedule_csv",
]
