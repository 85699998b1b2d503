"""``dp3 bench robust INSTANCE PLAN --runs 200 --drill-cv 0.2``: the fan-out's speed-up, side by side.

The same runs (seeds ``--seed`` to ``--seed + runs - 1``) of one plan, first
serially in this process, then on a local Dask cluster of ``--workers``
processes (default 2), then, with ``--scheduler``, on that running cluster.
Prints per mode the wall time, the wall time per run (s), the ratio to the
serial wall time, the mean time one run took inside its worker (s), the load
average, the CPU time of a run (s, what a run costs whatever the load), and whether the statistics (and every run's record, wall times
aside) are identical to the serial ones: they must be, the scenario of a run
depends on its seed only. Exit status 1 when they differ or a run failed.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from ..cli.common import add_force, help_text, output_path
from ..cli.robust import add_uncertainty, load_plans, options_from
from ..errors import InputError, Problem
from ..instance import load_instance
from ..robust.sweep import comparable, items_for, run_all, summarise
from .tables import markdown, resolve


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robust", help="robust runs: serial against a local Dask cluster (and a scheduler)",
                       description=help_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("instance", help="dp3-instance/1 file (or a bundled bench name)")
    p.add_argument("plan", help="dp3-plan/1 file")
    p.add_argument("--runs", type=int, default=200, help="runs (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first run (default 0)")
    add_uncertainty(p)
    p.set_defaults(workers=2)
    p.add_argument("--json", metavar="FILE", help="write the figures and the statistics as JSON")
    add_force(p)
    p.set_defaults(func=run)


def _load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def run(args: argparse.Namespace) -> int:
    if args.runs < 1:
        raise InputError(Problem("--runs", str(args.runs), "expected a positive number of runs"))
    if args.workers < 2:
        raise InputError(Problem("--workers", str(args.workers), "expected at least 2 (the serial run is always done)"))
    options = options_from(args)
    out = output_path(args.json, args.force) if args.json else None
    instance = load_instance(resolve(args.instance))
    plans, labels = load_plans(instance, [args.plan])
    items = items_for(1, args.runs, args.seed)
    modes = [("serial", None, 1), (f"local cluster, {args.workers} workers", None, args.workers)]
    if args.scheduler:
        modes.append((f"scheduler {args.scheduler}", args.scheduler, None))
    rows, docs, reference, ok = [], [], None, True
    serial_wall = None
    for name, scheduler, workers in modes:
        load0 = _load()
        records, res = run_all(instance, plans, items, options, scheduler=scheduler, workers=workers,
                               retries=args.retries)
        if res.interrupted:
            print(f"interrupted during {name}: {len(records)} of {len(items)} runs finished")
            return 130
        stats = summarise(labels, plans, records)[0]
        same = comparable(records)
        if reference is None:
            reference, serial_wall = (same, stats.to_json()), res.wall_s
        identical = same == reference[0] and stats.to_json() == reference[1]
        ok = ok and identical and not stats.failed
        per_run = [r["wall_s"] for r in records]
        cpu = [r["cpu_s"] for r in records]
        rows.append({"mode": name, "where": res.where, "runs": len(records), "wall (s)": res.wall_s,
                     "per run (s)": res.wall_s / max(1, len(records)),
                     "x serial": res.wall_s / serial_wall if serial_wall else None,
                     "in worker (s/run)": sum(per_run) / max(1, len(per_run)),
                     "CPU (s/run)": sum(cpu) / max(1, len(cpu)),
                     "load": f"{load0:.1f}-{_load():.1f}", "P90 (s)": stats.p90_s, "failed": len(stats.failed),
                     "identical to serial": "yes" if identical else "NO"})
        docs.append({"mode": name, "where": res.where, "wall_s": res.wall_s, "stats": stats.to_json()})
        print(f"{name}: {res.wall_s:.1f} s on {res.where}", flush=True)
    print(f"{instance.name}: {args.runs} runs of {args.plan} (nominal TTC {plans[0].ttc_s:.1f} s), "
          f"{json.dumps(options.uncertainty.to_json())}; {os.cpu_count()} cores")
    print(markdown(rows, list(rows[0])))
    if out is not None:
        Path(out).write_text(json.dumps({"instance": instance.name, "plan": args.plan, "runs": args.runs,
                                         "rows": rows, "modes": docs}, indent=1) + "\n", encoding="utf-8")
    return 0 if ok else 1
