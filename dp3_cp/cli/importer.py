"""``dp3 import iredes|csv``: a mine's drill plan, a GeoJSON geofence and a fleet file -> an instance.

::

    dp3 import iredes PLAN.xml --geofence auto --fleet FLEET.json -o INSTANCE.json
    dp3 import csv COLLARS.csv --geofence FENCE.geojson --fleet FLEET.json -o INSTANCE.json \\
        --columns HoleID=Name,Depth=Length

``--geofence`` takes a GeoJSON polygon, a DXF closed polyline, a Surpac
string file (.str), or ``auto``: the collars' hull buffered by a margin for
the fleet's largest rig (``--fence-margin M`` to set it). The heading grid is
turned to the pattern's rows (``--heading-offset DEG`` to set it). Holes the
file marks drilled are left out. Each decision is printed (the import log) and
written into the instance's description.

The instance written is validated like any ``dp3-instance/1`` file (so it
passes ``dp3 check``'s format checks) and embeds the rig models. Exit codes: 0
written, 2 an input is invalid (file, place and what was expected are named),
5 the output exists and ``--force`` was not given. The formats and
conventions are in :mod:`dp3_cp.io`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .. import io as dio
from ..errors import ExitCode, InputError, Problem
from ..instance import Instance, save_instance
from .common import add_force, output_path


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--geofence", required=True, metavar="FENCE|auto",
                   help="the boundary: GeoJSON (role=geofence, else the largest polygon; others obstacles), DXF "
                        "(closed polylines) or Surpac .str (closed strings), the largest outline the geofence and "
                        "those inside it obstacles; or auto: the collars' hull buffered by --fence-margin")
    p.add_argument("--fence-margin", type=float, metavar="M",
                   help="with --geofence auto: margin (m) around the edge holes (default: from the rig models, "
                        "room for the largest rig to stand on an edge hole and turn round)")
    p.add_argument("--fence-hull", choices=("concave", "convex"), default="concave",
                   help="with --geofence auto: the hull of the collars (default concave)")
    p.add_argument("--heading-offset", type=float, metavar="DEG",
                   help="offset (deg, CCW from east) of the approach headings (default: from the pattern's rows)")
    p.add_argument("--fleet", required=True, metavar="FLEET.json",
                   help="JSON with the 'rigs' and 'models' of the bench")
    p.add_argument("-o", "--output", required=True, metavar="INSTANCE.json", help="the instance file to write")
    p.add_argument("--name", help="instance name (default: the drill plan's file name without extension)")
    p.add_argument("--origin", default="none", metavar="auto|none|X,Y",
                   help="shift every coordinate so that this point (m) becomes (0, 0); auto: the geofence's "
                        "south-west corner rounded down to 100 m (default: none)")
    add_force(p)


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("import", help="import a drill plan (IREDES XML or collar CSV) as an instance",
                            description="Build a dp3-instance/1 file from a mine's drill plan, a GeoJSON "
                                        "geofence and a fleet file.")
    kinds = parser.add_subparsers(dest="kind", metavar="KIND")
    kinds.required = True
    p = kinds.add_parser("iredes", help="an IREDES DrillPlan XML file (DRPPlan)")
    p.add_argument("plan", metavar="PLAN.xml")
    p.add_argument("--axis-order", choices=dio.AXIS_ORDERS, default=dio.DEFAULT_AXIS_ORDER,
                   help="ne: PointX is the northing, PointY the easting (Epiroc files; the default); "
                        "en: PointX is the easting")
    p.add_argument("--hole-id", choices=("HoleId", "HoleName"), default="HoleId",
                   help="element that gives the target id (default: HoleId)")
    _common(p)
    p.set_defaults(func=run_iredes)
    c = kinds.add_parser("csv", help="a collar CSV (Kirra, Surpac, Deswik headers; Kirra's headerless layouts)")
    c.add_argument("collars", metavar="COLLARS.csv")
    c.add_argument("--columns", default="", metavar="HoleID=NAME,...",
                   help="columns the header synonyms do not find, by header name or 1-based number, e.g. "
                        "HoleID=Name,Easting=X,Depth=Length or HoleID=3,Easting=4,Northing=5 (headerless); "
                        "names: " + ", ".join(dio.COLUMNS))
    _common(c)
    c.set_defaults(func=run_csv)


def _options(args: argparse.Namespace) -> dict:
    """The keyword arguments the two importers share."""
    if args.fence_margin is not None and str(args.geofence).lower() != "auto":
        raise InputError(Problem("", "--fence-margin", "applies to --geofence auto only"))
    return {"name": args.name, "origin": dio.parse_origin(args.origin), "fence_margin": args.fence_margin,
            "fence_hull": args.fence_hull,
            "heading_offset": "auto" if args.heading_offset is None else args.heading_offset}


def _finish(instance: Instance, out: Path, force: bool, notes: list[str]) -> int:
    save_instance(instance, out, overwrite=force)
    for note in notes:
        print(note)
    n_obs = len(instance.obstacles)
    print(f"wrote {out}: {len(instance.targets)} holes, {len(instance.rigs)} rigs, "
          f"{n_obs} obstacle{'' if n_obs == 1 else 's'}")
    return int(ExitCode.OK)


def run_iredes(args: argparse.Namespace) -> int:
    out = output_path(args.output, args.force)
    notes: list[str] = []
    inst = dio.import_iredes(args.plan, args.geofence, args.fleet, axis_order=args.axis_order,
                             id_field=args.hole_id, notes=notes, **_options(args))
    return _finish(inst, out, args.force, notes)


def run_csv(args: argparse.Namespace) -> int:
    out = output_path(args.output, args.force)
    notes: list[str] = []
    inst = dio.import_collars(args.collars, args.geofence, args.fleet, columns=dio.parse_column_map(args.columns),
                              notes=notes, **_options(args))
    return _finish(inst, out, args.force, notes)
