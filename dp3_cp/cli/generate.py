"""``dp3 generate -o FILE [options]``: make a bench with :mod:`dp3_cp.generate`.

Parameters come, in this order of precedence, from the options given on the
command line, from ``--params FILE.json`` (a JSON object of
:class:`~dp3_cp.generate.GeneratorParams` keys), from ``--from INSTANCE`` (the
parameters recorded in a generated bench, to regenerate it) or from
``--bundled NAME`` (one of the benches of ``instances/``). The output is never
replaced without ``--force``.

``dp3 generate --corpus DIR [--seed N]`` writes the seeded generality corpus
(:mod:`dp3_cp.corpus`, docs/CORPUS.md) to DIR instead.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import InputError, Problem
from ..generate import bundled_params, generate, params_from_description, write_bench
from ..generate_params import AUTO_RULES, INFEASIBLE_KINDS, SIDES, params_from_json
from ..instance import parse_instance
from ..validate import read_json
from .common import add_force, output_path, help_text


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _ints(text: str) -> list[int]:
    try:
        return [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}") from None


def _polygon(text: str) -> list[list[float]]:
    """``x,y;x,y;x,y`` (a polygon) or ``x0,y0,x1,y1`` (a rectangle by two corners)."""
    try:
        if ";" in text:
            pts = [[float(v) for v in p.split(",")] for p in text.split(";") if p.strip()]
            if any(len(p) != 2 for p in pts) or len(pts) < 3:
                raise ValueError
            return pts
        x0, y0, x1, y1 = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a rectangle x0,y0,x1,y1 or a polygon x,y;x,y;x,y, got {text!r}") from None
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def _names(text: str) -> list[str]:
    return [v.strip() for v in text.split(",") if v.strip()]


def _counts(text: str) -> dict[str, int]:
    try:
        return {k.strip(): int(v) for k, v in (item.split("=") for item in text.split(",") if item.strip())}
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected KIND=N[,KIND=N...], got {text!r}") from None


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("generate", help="generate a bench (drill pattern, geofence, obstacles, rigs)",
                       description=help_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-o", "--output", help="instance file to write (dp3-instance/1); required unless --corpus")
    add_force(p)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--params", metavar="FILE", help="JSON object of generator parameters")
    src.add_argument("--from", dest="from_instance", metavar="INSTANCE",
                     help="regenerate a bench from the parameters recorded in its description")
    src.add_argument("--corpus", metavar="DIR",
                     help="write the seeded generality corpus (docs/CORPUS.md) to DIR, with its index.json; "
                          "--seed picks the corpus (default 0)")
    src.add_argument("--bundled", metavar="NAME", choices=sorted(bundled_params()),
                     help="parameters of a bundled bench: " + ", ".join(sorted(bundled_params())))
    g = p.add_argument_group("pattern (in the pattern frame: rows along +x, row k at y = k * burden)")
    g.add_argument("--name", help="instance name (default: the output file's stem)")
    g.add_argument("--rows", type=int, help="number of rows (with --holes-per-row N: N holes in each row)")
    g.add_argument("--holes-per-row", type=_ints, metavar="N[,N...]",
                   help="holes in each row: one number for every row, or one per row")
    g.add_argument("--spacing", type=float, help="distance between holes along a row, m (default 16)")
    g.add_argument("--burden", type=float, help="distance between rows, m (default 14)")
    g.add_argument("--pattern", choices=["staggered", "square", "random"],
                   help="default staggered; random: Poisson-disc positions, as many as the rows would hold")
    g.add_argument("--min-spacing", type=float, help="random pattern: least distance between holes, m "
                                                     "(default min(spacing, burden))")
    g.add_argument("--arc-radius", type=float, help="bend the rows along concentric arcs, row 1 on this radius, "
                                                    "m (negative: bent the other way; default 0, straight)")
    g.add_argument("--jitter", type=float, help="hole positions move by at most this much per axis, m")
    g.add_argument("--rotation", type=float, dest="rotation_deg", help="rotation of the whole bench, deg CCW")
    g.add_argument("--depth", type=float, help="hole depth, m (default 15)")
    g.add_argument("--seed", type=int, help="seed of the jitter")
    g.add_argument("--headings", type=int, help="size of the heading grid (default 8)")
    g.add_argument("--subset-rows", type=_ints, metavar="R[,R...]", help="keep only these rows (1-based)")
    g.add_argument("--subset-ids", metavar="ID[,ID...]", help="keep only these hole ids")
    f = p.add_argument_group("geofence and obstacles")
    f.add_argument("--margins", type=_floats, metavar="XMIN,XMAX,YMIN,YMAX",
                   help="distance from the outermost holes to the fence beyond the row starts, the row ends, "
                        "row 1 and the last row, m (default 16,40,17,17)")
    f.add_argument("--obstacle", type=_polygon, action="append", metavar="POLY",
                   help="an obstacle, x0,y0,x1,y1 (rectangle) or x,y;x,y;x,y (polygon), pattern frame "
                        "(write --obstacle=-5,... when it starts with a minus); repeat for more")
    f.add_argument("--fence-notch", type=_polygon, action="append", metavar="POLY",
                   help="cut this polygon (pattern frame, as --obstacle) out of the fence, e.g. a corner for an "
                        "L-shaped bench; repeat for more")
    f.add_argument("--hole-clearance", type=float,
                   help="drop the holes closer than this to an obstacle or a notch, m (default 0: inside only)")
    r = p.add_argument_group("rigs (by default they start and park in the open strip beyond the row ends)")
    r.add_argument("--rigs", type=int, help="number of rigs (default 1)")
    r.add_argument("--model", action="append", dest="models", metavar="NAME",
                   help="rig model name (models/NAME.json); repeat to cycle models over the rigs")
    r.add_argument("--rig-gap", type=float, help="from the row ends to the rig footprints, m (default 15)")
    r.add_argument("--rig-clearance", type=float, help="between rig footprints and to the fence, m (default 2)")
    r.add_argument("--start-sides", type=_names, metavar="SIDE[,SIDE...]",
                   help="where each rig starts (cycled over the rigs): " + ", ".join(SIDES))
    r.add_argument("--park-sides", type=_names, metavar="SIDE[,SIDE...]",
                   help="where each rig parks (cycled; default: its start side)")
    r.add_argument("--rules", metavar="FILE", help="JSON file holding the instance's rules object")
    r.add_argument("--auto-rules", type=_counts, metavar="KIND=N[,...]",
                   help="seeded rules on N holes each, kinds " + ", ".join(AUTO_RULES))
    r.add_argument("--infeasible", choices=INFEASIBLE_KINDS, help="make the bench infeasible on purpose")
    r.add_argument("--decimals", type=int, help="decimals kept on coordinates and headings (default 6)")
    r.add_argument("--purpose", help="one line saying what the bench is for")
    p.set_defaults(func=run)


def collect_params(args: argparse.Namespace) -> dict[str, Any]:
    """The parameter object: from --params/--from/--bundled, overridden by the options given."""
    doc: dict[str, Any] = {}
    if args.params:
        raw = read_json(args.params)
        if not isinstance(raw, dict):
            raise InputError(Problem(args.params, "(top level)", "expected an object of generator parameters"))
        doc = raw
    elif args.from_instance:
        raw = read_json(args.from_instance)
        inst = parse_instance(raw, Path(args.from_instance).name, instance_file=args.from_instance)
        doc = params_from_description(inst.description, Path(args.from_instance).name).to_json()
    elif args.bundled:
        doc = bundled_params()[args.bundled].to_json()
    over = {k: getattr(args, k) for k in ("spacing", "burden", "pattern", "jitter", "rotation_deg", "depth", "seed",
                                          "headings", "rigs", "models", "rig_gap", "rig_clearance", "purpose",
                                          "subset_rows", "min_spacing", "arc_radius", "hole_clearance",
                                          "start_sides", "park_sides", "auto_rules", "infeasible", "decimals")}
    doc.update({k: v for k, v in over.items() if v is not None})
    if args.subset_ids:
        doc["subset_ids"] = [s.strip() for s in args.subset_ids.split(",") if s.strip()]
    if args.holes_per_row is not None:
        hpr = args.holes_per_row
        if len(hpr) == 1:
            hpr = hpr * (args.rows or 1)
        elif args.rows is not None and args.rows != len(hpr):
            raise InputError(Problem("command line", "--holes-per-row",
                                     f"expected {args.rows} counts (--rows {args.rows}), got {len(hpr)}"))
        doc["holes_per_row"] = hpr
    elif args.rows is not None:
        base = doc.get("holes_per_row") or [10]
        doc["holes_per_row"] = [base[k % len(base)] for k in range(args.rows)]
    if args.margins is not None:
        if len(args.margins) != 4:
            raise InputError(Problem("command line", "--margins",
                                     f"expected 4 numbers XMIN,XMAX,YMIN,YMAX, got {len(args.margins)}"))
        doc["margins"] = dict(zip(("x_min", "x_max", "y_min", "y_max"), args.margins))
    if args.obstacle:
        doc["obstacles"] = args.obstacle
    if args.fence_notch:
        doc["fence_notches"] = args.fence_notch
    if args.rules:
        doc["rules"] = read_json(args.rules)
    if args.name:
        doc["name"] = args.name
    elif not doc.get("name"):
        doc["name"] = Path(args.output).stem
    doc.setdefault("holes_per_row", [10])
    return doc


def run(args: argparse.Namespace) -> int:
    if args.corpus:
        from ..corpus import write_corpus
        index = write_corpus(args.corpus, args.seed or 0, force=args.force)
        bad = sum(e["expected"] == "infeasible" for e in index)
        print(f"{args.corpus}: {len(index)} benches ({bad} infeasible on purpose), index.json")
        return 0
    if not args.output:
        raise InputError(Problem("command line", "--output", "expected an instance file to write (or --corpus DIR)"))
    out = output_path(args.output, args.force)
    params = params_from_json(collect_params(args), "generator parameters")
    inst = generate(params)
    write_bench(inst, out, overwrite=True)
    n_h, n_r = len(inst.targets), len(inst.rigs)
    print(f"{out}: {inst.name}: {n_h} hole{'s' if n_h != 1 else ''}, {n_r} rig{'s' if n_r != 1 else ''}")
    return 0
