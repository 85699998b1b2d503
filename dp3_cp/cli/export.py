"""``dp3 export``: a plan to a per-hole schedule CSV, GeoJSON and per-rig IREDES drill plans; a bench's holes
to IREDES XML or collar CSV.

::

    dp3 export INSTANCE.json PLAN.json --schedule schedule.csv --geojson plan.geojson --iredes rigs/
    dp3 export INSTANCE.json --iredes holes.xml --csv collars.csv

Coordinates go back to the mine grid: the instance's ``origin`` (kept by
``dp3 import --origin``) is added back by default; ``--origin X,Y`` gives
another, ``--origin none`` writes the instance's own coordinates. With a
plan, ``--iredes DIR`` writes one IREDES DRPPlan per rig into the folder DIR
(``<instance>_<rig>.xml``: the rig's holes in drilling order, with the
checksum Surface Manager and Kirra write); without a plan ``--iredes FILE``
writes all the instance's holes. Every output is checked before anything is
written: exit code 5 when one exists and ``--force`` is not given, 2 when an
input is invalid or the plan is not for this instance. The formats are in
:mod:`dp3_cp.io`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .. import io as dio
from ..errors import ExitCode, InputError, Problem
from ..instance import Instance, load_instance
from ..plan import load_plan_for
from .common import add_force, output_path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="export a plan (schedule CSV, GeoJSON, per-rig IREDES) or a bench's holes",
                       description="Write a plan as a per-hole schedule CSV, as GeoJSON and as one IREDES drill "
                                   "plan per rig, or the holes of an instance as an IREDES drill plan or a collar "
                                   "CSV, in the mine grid (the instance's origin added back).")
    p.add_argument("instance", metavar="INSTANCE.json")
    p.add_argument("plan", nargs="?", metavar="PLAN.json", help="the plan (needed by --schedule and --geojson)")
    p.add_argument("--schedule", metavar="FILE.csv", help="per-hole schedule of the plan, with collar coordinates")
    p.add_argument("--geojson", metavar="FILE.geojson", help="paths, holes and site of the plan as GeoJSON")
    p.add_argument("--iredes", metavar="DIR|FILE.xml",
                   help="with a plan: a folder for one IREDES DRPPlan per rig (its holes in drilling order); "
                        "without: the instance's holes as one IREDES drill plan")
    p.add_argument("--csv", metavar="FILE.csv", help="the instance's holes as a collar CSV")
    p.add_argument("--axis-order", choices=dio.AXIS_ORDERS, default=dio.DEFAULT_AXIS_ORDER,
                   help="for --iredes: ne writes the northing as PointX (default), en the easting")
    p.add_argument("--elevation", type=float, default=0.0, metavar="Z",
                   help="collar elevation (m) for --iredes and --csv of holes with none (default 0)")
    p.add_argument("--origin", default="instance", metavar="instance|none|X,Y",
                   help="add this point (m) to every coordinate written (default: the instance's origin)")
    add_force(p)
    p.set_defaults(func=run)


def _offset(text: str, instance_origin: tuple[float, float] | None) -> tuple[float, float]:
    if text.strip().lower() == "instance":
        return instance_origin or (0.0, 0.0)
    origin = dio.parse_origin(text)
    if origin == "auto":
        raise InputError(Problem("", "--origin", "expected instance, none or X,Y in metres (auto applies to "
                                                 "imports only)"))
    return (0.0, 0.0) if origin == "none" else origin  # type: ignore[return-value]


def _rig_files(instance: Instance, folder: Path, plan_rigs: list[str]) -> dict[str, Path]:
    return {rid: folder / f"{instance.name}_{rid}.xml" for rid in plan_rigs}


def run(args: argparse.Namespace) -> int:
    outputs = {k: getattr(args, k) for k in ("schedule", "geojson", "iredes", "csv") if getattr(args, k)}
    if not outputs:
        raise InputError(Problem("", "", "nothing to export: give --schedule, --geojson, --iredes or --csv"))
    if ("schedule" in outputs or "geojson" in outputs) and not args.plan:
        raise InputError(Problem("", "", "--schedule and --geojson export a plan: give PLAN.json after INSTANCE.json"))
    if args.origin.strip().lower() != "instance":
        _offset(args.origin, None)  # a bad --origin is reported before any file is read
    instance = load_instance(args.instance)
    plan = load_plan_for(instance, args.plan) if args.plan else None
    offset = _offset(args.origin, instance.origin)
    per_rig: dict[str, Path] = {}
    if plan is not None and "iredes" in outputs:
        folder = Path(outputs.pop("iredes"))
        if folder.exists() and not folder.is_dir():
            raise InputError(Problem("", "--iredes", f"{folder}: with a plan, --iredes names a folder (one file "
                                                     f"per rig), got an existing file"))
        per_rig = _rig_files(instance, folder, [rp.id for rp in plan.rigs])
        for f in per_rig.values():
            output_path(f, args.force)
    paths = {k: output_path(v, args.force) for k, v in outputs.items()}  # all checked before any is written
    written: list[str] = []
    if "schedule" in paths:
        assert plan is not None
        dio.write_schedule_csv(instance, plan, paths["schedule"], overwrite=args.force, origin=offset)
        written.append(f"{paths['schedule']} (schedule)")
    if "geojson" in paths:
        assert plan is not None
        dio.write_plan_geojson(instance, plan, paths["geojson"], overwrite=args.force, origin=offset)
        written.append(f"{paths['geojson']} (GeoJSON)")
    holes = dio.instance_holes(instance, offset)
    if per_rig:
        assert plan is not None
        by_id = {h.id: h for h in holes}
        for rid, order in dio.drill_orders(plan).items():
            dio.write_iredes([by_id[h] for h in order], per_rig[rid], overwrite=args.force,
                             plan_id=f"{instance.name}_{rid}", axis_order=args.axis_order, elevation=args.elevation,
                             comment=f"dp3 plan {Path(args.plan).name}: drill order of rig {rid}")
        written.append(f"{len(per_rig)} IREDES drill plans in {folder} (one per rig, axis order {args.axis_order})")
    if "iredes" in paths:
        dio.write_iredes(holes, paths["iredes"], overwrite=args.force, plan_id=instance.name,
                         axis_order=args.axis_order, elevation=args.elevation)
        written.append(f"{paths['iredes']} (IREDES, axis order {args.axis_order})")
    if "csv" in paths:
        dio.write_collars(holes, paths["csv"], overwrite=args.force, elevation=args.elevation)
        written.append(f"{paths['csv']} (collar CSV)")
    if offset != (0.0, 0.0):
        written.append(f"mine grid: origin {dio.fmt_m(offset[0])},{dio.fmt_m(offset[1])} added")
    print("wrote " + ", ".join(written))
    return int(ExitCode.OK)
