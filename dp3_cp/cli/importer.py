"""``dp3 import iredes|csv``: a mine's drill plan, a GeoJSON geofence and a fleet file -> an instance.

::

    dp3 import iredes PLAN.xml --geofence FENCE.geojson --fleet FLEET.json -o INSTANCE.json
    dp3 import csv COLLARS.csv --geofence FENCE.geojson --fleet FLEET.json -o INSTANCE.json \\
        --columns HoleID=Name,Depth=Length

The instance written is validated like any ``dp3-instance/1`` file (so it
passes ``dp3 check``'s format checks) and embeds the rig models. Exit codes: 0
written, 2 an input is invalid (file, place and what was expected are named),
5 the output exists and ``--force`` was not given. The formats and
conventions are in :mod:`dp3_cp.io`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import io as dio
from ..errors import ExitCode
from ..instance import Instance, save_instance
from .common import add_force, output_path


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--geofence", required=True, metavar="FENCE.geojson",
                   help="GeoJSON with the geofence (role=geofence, else the largest polygon) and obstacles")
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
    c = kinds.add_parser("csv", help="a collar CSV (HoleID, Easting, Northing, Elevation, Depth)")
    c.add_argument("collars", metavar="COLLARS.csv")
    c.add_argument("--columns", default="", metavar="HoleID=NAME,...",
                   help="header names of the columns when they differ, e.g. HoleID=Name,Easting=X,Depth=Length")
    _common(c)
    c.set_defaults(func=run_csv)


def _finish(instance: Instance, out: Path, force: bool) -> int:
    save_instance(instance, out, overwrite=force)
    outside = dio.holes_outside(instance)
    n_obs = len(instance.obstacles)
    print(f"wrote {out}: {len(instance.targets)} holes, {len(instance.rigs)} rigs, "
          f"{n_obs} obstacle{'' if n_obs == 1 else 's'}")
    if outside:
        shown = ", ".join(outside[:10]) + (", ..." if len(outside) > 10 else "")
        print(f"warning: {len(outside)} holes lie outside the geofence: {shown} (dp3 check will reject the bench)",
              file=sys.stderr)
    return int(ExitCode.OK)


def run_iredes(args: argparse.Namespace) -> int:
    out = output_path(args.output, args.force)
    inst = dio.import_iredes(args.plan, args.geofence, args.fleet, name=args.name, axis_order=args.axis_order,
                             id_field=args.hole_id, origin=dio.parse_origin(args.origin))
    return _finish(inst, out, args.force)


def run_csv(args: argparse.Namespace) -> int:
    out = output_path(args.output, args.force)
    inst = dio.import_collars(args.collars, args.geofence, args.fleet, name=args.name,
                              columns=dio.parse_column_map(args.columns), origin=dio.parse_origin(args.origin))
    return _finish(inst, out, args.force)
