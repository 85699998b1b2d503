"""``dp3 export``: a plan to a per-hole schedule CSV and GeoJSON; a bench's holes to IREDES XML or collar CSV.

::

    dp3 export INSTANCE.json PLAN.json --schedule schedule.csv --geojson plan.geojson
    dp3 export INSTANCE.json --iredes holes.xml --csv collars.csv --origin 512300,7012400

``--origin X,Y`` adds back the local origin an import subtracted (see the
instance's description), so files go back to the mine grid. Every output is
checked before anything is written: exit code 5 when one exists and
``--force`` is not given, 2 when an input is invalid or the plan is not for
this instance. The formats are in :mod:`dp3_cp.io`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .. import io as dio
from ..errors import ExitCode, InputError, Problem
from ..instance import load_instance
from ..plan import load_plan_for
from .common import add_force, output_path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="export a plan (schedule CSV, GeoJSON) or a bench's holes (IREDES, CSV)",
                       description="Write a plan as a per-hole schedule CSV and as GeoJSON, or the holes of "
                                   "an instance as an IREDES drill plan or a collar CSV.")
    p.add_argument("instance", metavar="INSTANCE.json")
    p.add_argument("plan", nargs="?", metavar="PLAN.json", help="the plan (needed by --schedule and --geojson)")
    p.add_argument("--schedule", metavar="FILE.csv", help="per-hole schedule of the plan")
    p.add_argument("--geojson", metavar="FILE.geojson", help="paths, holes and site of the plan as GeoJSON")
    p.add_argument("--iredes", metavar="FILE.xml", help="the instance's holes as an IREDES drill plan")
    p.add_argument("--csv", metavar="FILE.csv", help="the instance's holes as a collar CSV")
    p.add_argument("--axis-order", choices=dio.AXIS_ORDERS, default=dio.DEFAULT_AXIS_ORDER,
                   help="for --iredes: ne writes the northing as PointX (default), en the easting")
    p.add_argument("--elevation", type=float, default=0.0, metavar="Z",
                   help="collar elevation (m) for --iredes and --csv (instances carry none; default 0)")
    p.add_argument("--origin", default="none", metavar="none|X,Y",
                   help="add this point (m) to every coordinate written (default: none)")
    add_force(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    outputs = {k: getattr(args, k) for k in ("schedule", "geojson", "iredes", "csv") if getattr(args, k)}
    if not outputs:
        raise InputError(Problem("", "", "nothing to export: give --schedule, --geojson, --iredes or --csv"))
    if ("schedule" in outputs or "geojson" in outputs) and not args.plan:
        raise InputError(Problem("", "", "--schedule and --geojson export a plan: give PLAN.json after INSTANCE.json"))
    origin = dio.parse_origin(args.origin)
    if origin == "auto":
        raise InputError(Problem("", "--origin", "expected none or X,Y in metres (auto applies to imports only)"))
    offset = (0.0, 0.0) if origin == "none" else origin
    paths = {k: output_path(v, args.force) for k, v in outputs.items()}  # all checked before any is written
    instance = load_instance(args.instance)
    plan = None
    if args.plan:
        plan = load_plan_for(instance, args.plan)
    written: list[str] = []
    if "schedule" in paths:
        assert plan is not None
        dio.write_schedule_csv(instance, plan, paths["schedule"], overwrite=args.force)
        written.append(f"{paths['schedule']} (schedule)")
    if "geojson" in paths:
        assert plan is not None
        dio.write_plan_geojson(instance, plan, paths["geojson"], overwrite=args.force, origin=offset)
        written.append(f"{paths['geojson']} (GeoJSON)")
    holes = dio.instance_holes(instance, offset)
    if "iredes" in paths:
        dio.write_iredes(holes, paths["iredes"], overwrite=args.force, plan_id=instance.name,
                         axis_order=args.axis_order, elevation=args.elevation)
        written.append(f"{paths['iredes']} (IREDES, axis order {args.axis_order})")
    if "csv" in paths:
        dio.write_collars(holes, paths["csv"], overwrite=args.force, elevation=args.elevation)
        written.append(f"{paths['csv']} (collar CSV)")
    print("wrote " + ", ".join(written))
    return int(ExitCode.OK)
