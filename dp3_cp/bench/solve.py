"""``dp3 bench solve``: the CP-SAT planner on the bundled benches, as a table.

Each bench runs in a fresh process (so peak memory is its own: the process's
maximum resident set size), with the given time limit (bench300: its own,
longer limit), counted from the start of ``solve_cp`` with the oracle's table
building included (column ``tables_s``). Columns: time to the first verified plan, TTC of the best
verified plan found by 10 s and by 60 s of wall time (from the run's history),
the final TTC, the lower bound (assignment relaxation, a bound on every plan),
the gap, lazy iterations and cuts, peak memory. Writes ``solve.md`` and
``solve.csv`` to ``--out`` (never replacing files without ``--force``). While it
runs, stderr shows the benches done / total (a bar on a terminal, a line per
bench elsewhere); each bench's row goes to stdout as it ends.
"""
from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

from ..cli.common import add_force, output_path, help_text
from ..progress import Steps
from . import tables

DEFAULT_BENCHES = ("tiny4", "tiny8", "tiny_rules", "bench27", "bench53", "bench76", "bench91", "bench300")
COLUMNS = ("bench", "holes", "rigs", "status", "tables_s", "first_s", "ttc_10s", "ttc_60s", "ttc_s", "bound_s", "gap_pct",
           "iterations", "cuts", "wall_s", "peak_mib")


def _run_one(path: str, time_limit: float, workers: int, seed: int, cache_dir: str | None) -> dict:
    from ..cp.solve import solve_cp
    from ..instance import load_instance
    from ..motion.oracle import Oracle

    inst = load_instance(path)
    t0 = time.monotonic()
    res = solve_cp(inst, time_limit=time_limit, workers=workers, seed=seed,
                   oracle=Oracle(inst, cache_dir=cache_dir))
    wall = time.monotonic() - t0

    def by(t: float):
        vals = [ttc for (w, ttc, _) in res.history if w <= t and ttc is not None]
        return min(vals) if vals else None

    return {"bench": inst.name, "holes": len(inst.targets), "rigs": len(inst.rigs), "status": res.status,
            "tables_s": res.stats.get("tables_s"),
            "first_s": res.time_to_first_s, "ttc_10s": by(10.0), "ttc_60s": by(60.0), "ttc_s": res.ttc_s,
            "bound_s": res.lower_bound_s, "gap_pct": None if res.gap is None else 100 * res.gap,
            "iterations": res.iterations, "cuts": res.stats.get("cuts"), "wall_s": wall,
            "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def markdown(rows: list[dict], note: str) -> str:
    return tables.markdown(rows, COLUMNS) + f"\n{note}\n"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("solve", help="CP-SAT planner on the bundled benches (markdown + CSV table)",
                       description=help_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("benches", nargs="*", help=f"instance files or names in instances/ (default: {' '.join(DEFAULT_BENCHES)})")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S", help="per bench (default 60)")
    p.add_argument("--time-limit-300", type=float, default=120.0, metavar="S", help="for bench300 (default 120)")
    p.add_argument("--workers", type=int, default=2, metavar="N")
    p.add_argument("--seed", type=int, default=0, metavar="N")
    p.add_argument("--out", default="out/bench", metavar="DIR", help="folder for solve.md and solve.csv")
    p.add_argument("--cache-dir", metavar="DIR",
                   help="motion oracle table cache (warm tables: tables_s is then the time to read them)")
    add_force(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    md_path = output_path(Path(args.out) / "solve.md", args.force)
    csv_path = output_path(Path(args.out) / "solve.csv", args.force)
    rows = []
    benches = [Path(tables.resolve(b)) for b in args.benches or DEFAULT_BENCHES]
    steps = Steps(len(benches))
    for path in benches:
        limit = args.time_limit_300 if path.stem == "bench300" else args.time_limit
        row = tables.run_isolated(_run_one, (str(path), limit, args.workers, args.seed, args.cache_dir),
                                  {"bench": path.stem})
        rows.append(row)
        steps.write(" | ".join(f"{c}={tables.fmt(row.get(c))}" for c in COLUMNS), file=sys.stdout)
        steps.advance(f"{path.stem}: {row.get('status', '?')}")
    steps.close()
    note = (f"time limit {args.time_limit:g} s per bench ({args.time_limit_300:g} s for bench300), counted "
            f"from the start of solve_cp, motion-oracle tables included (tables_s; "
            f"{'cache ' + args.cache_dir if args.cache_dir else 'no table cache'}); "
            f"{args.workers} CP-SAT workers, seed {args.seed}; bound: assignment relaxation "
            f"(dp3_cp.cp.bounds); peak_mib: max resident set of the bench's process.")
    md_path.write_text(markdown(rows, note), encoding="utf-8")
    tables.write_csv(rows, COLUMNS, csv_path)
    print(f"{md_path}, {csv_path}")
    return 0
