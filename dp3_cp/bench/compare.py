"""``dp3 bench compare``: the heuristic search (with and without sequence patterns) against CP-SAT.

For each bench (default bench27, bench53, bench76, the paper's Table 1), runs
``solve_search`` with the bundled sequence patterns, ``solve_search`` without
them, and ``solve_cp``, each with the same wall-time limit and a fresh motion
oracle, in a fresh process each (no cache shared between runs). Columns: status,
time to the first verified plan, TTC, lower bound, gap, wall time, and for the
search its nodes, backtracks and oracle calls. Writes ``compare.md``,
``compare.csv`` and ``compare.png`` (time to first plan per bench and solver,
runs without a plan drawn at the limit, hatched) to ``--out``, never replacing
files without ``--force``. Timings depend on the machine: the table says which.

``--start-rows`` runs the paper's start-row experiment instead, on bench91 (2 rigs,
8 rows): the search with the row plan rig 1 rows 1-4 / rig 2 rows 5-8, then with
rig 1 rows 4-1 / rig 2 rows 5-8, and CP-SAT told nothing; ``start_rows.md`` / ``.csv``.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..cli.common import add_force, output_path, help_text
from . import tables
from .tables import machine

DEFAULT_BENCHES = ("bench27", "bench53", "bench76")
VARIANTS = ("search+patterns", "search", "cp-sat")
COLUMNS = ("bench", "holes", "rigs", "solver", "status", "first_s", "ttc_s", "bound_s", "gap_pct", "wall_s",
           "nodes", "backtracks", "oracle_calls")


def run_variant(path: str, variant: str, time_limit: float, workers: int, seed: int) -> dict:
    """One solver variant on one bench (in this process); its table row."""
    from ..instance import load_instance

    inst = load_instance(path)
    t0 = time.monotonic()
    if variant == "cp-sat":
        from ..cp.solve import solve_cp
        res = solve_cp(inst, time_limit=time_limit, workers=workers, seed=seed)
    else:
        from ..search import solve_search
        res = solve_search(inst, time_limit=time_limit, patterns=(variant == "search+patterns"), seed=seed)
    wall = time.monotonic() - t0
    if res.plan is not None:  # every plan in a table is a verified one
        from ..verify import verify
        if verify(inst, res.plan):
            raise RuntimeError(f"{variant} returned a plan that fails verify on {inst.name}")
    return {"bench": inst.name, "holes": len(inst.targets), "rigs": len(inst.rigs), "solver": variant,
            "status": res.status, "first_s": res.time_to_first_s, "ttc_s": res.ttc_s,
            "bound_s": res.lower_bound_s, "gap_pct": None if res.gap is None else 100 * res.gap, "wall_s": wall,
            "nodes": res.stats.get("nodes"), "backtracks": res.stats.get("backtracks"),
            "oracle_calls": res.stats.get("oracle_calls")}


START_ROW_PLANS = {"rig 1 rows 1-4, rig 2 rows 5-8": ((1, 2, 3, 4), (5, 6, 7, 8)),
                   "rig 1 rows 4-1, rig 2 rows 5-8": ((4, 3, 2, 1), (5, 6, 7, 8))}


def run_row_plan(path: str, label: str, time_limit: float, seed: int) -> dict:
    """The search with one of :data:`START_ROW_PLANS` (the first two rigs of the bench)."""
    from ..instance import load_instance
    from ..search import solve_search

    inst = load_instance(path)
    a, b = START_ROW_PLANS[label]
    t0 = time.monotonic()
    res = solve_search(inst, time_limit=time_limit, seed=seed,
                       row_plan={inst.rigs[0].id: list(a), inst.rigs[1].id: list(b)})
    wall = time.monotonic() - t0
    return {"bench": inst.name, "holes": len(inst.targets), "rigs": len(inst.rigs), "solver": f"search ({label})",
            "status": res.status, "first_s": res.time_to_first_s, "ttc_s": res.ttc_s, "bound_s": None,
            "gap_pct": None, "wall_s": wall, "nodes": res.stats.get("nodes"),
            "backtracks": res.stats.get("backtracks"), "oracle_calls": res.stats.get("oracle_calls")}


def _run(path: str, variant: str, time_limit: float, workers: int, seed: int) -> dict:
    if variant in START_ROW_PLANS:
        return run_row_plan(path, variant, time_limit, seed)
    return run_variant(path, variant, time_limit, workers, seed)


def run_isolated(path: str, variant: str, time_limit: float, workers: int, seed: int) -> dict:
    """One run in a fresh process; its row."""
    return tables.run_isolated(_run, (path, variant, time_limit, workers, seed),
                               {"bench": Path(path).stem, "solver": variant})


def markdown(rows: list[dict], time_limit: float, note: str) -> str:
    return f"Time limit {time_limit:g} s per run; {note}\n\n" + tables.markdown(rows, COLUMNS)


def plot(rows: list[dict], time_limit: float, path: Path) -> None:
    """Bar chart of the time to the first verified plan (s) per bench and solver."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    benches = list(dict.fromkeys(r["bench"] for r in rows))
    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    fig, ax = plt.subplots(figsize=(7, 4))
    width = 0.8 / max(1, len(solvers))
    for j, s in enumerate(solvers):
        for i, b in enumerate(benches):
            r = next((r for r in rows if r["bench"] == b and r["solver"] == s), None)
            if r is None:
                continue
            got = r.get("first_s")
            h = got if got is not None else time_limit
            ax.bar(i + j * width, h, width, color=f"C{j}", hatch=None if got is not None else "//",
                   alpha=1.0 if got is not None else 0.4, label=s if i == 0 else None)
    ax.set_xticks([i + width * (len(solvers) - 1) / 2 for i in range(len(benches))], benches)
    ax.set_ylabel("time to first verified plan (s)")
    ax.set_title(f"search vs CP-SAT (hatched: no plan within {time_limit:g} s)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="heuristic search with/without sequence patterns vs CP-SAT",
                       description=help_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("benches", nargs="*", default=list(DEFAULT_BENCHES),
                   help="bench names in instances/ or instance files (default bench27 bench53 bench76)")
    p.add_argument("--time-limit", type=float, default=300.0, metavar="S", help="per run, in s (default 300)")
    p.add_argument("--solvers", nargs="+", choices=VARIANTS, default=list(VARIANTS), help="variants to run")
    p.add_argument("--workers", type=int, default=2, metavar="N", help="CP-SAT worker threads (default 2)")
    p.add_argument("--seed", type=int, default=0, metavar="N")
    p.add_argument("--out", default="bench-out", metavar="DIR", help="folder for compare.md/.csv/.png")
    p.add_argument("--start-rows", action="store_true",
                   help="run the start-row experiment on bench91 instead (start_rows.md/.csv)")
    add_force(p)
    p.set_defaults(func=run)


def run_start_rows(args: argparse.Namespace) -> int:
    out = Path(args.out)
    md_path = output_path(out / "start_rows.md", args.force)
    csv_path = output_path(out / "start_rows.csv", args.force)
    path = tables.resolve("bench91")
    rows = []
    for v in (*START_ROW_PLANS, "cp-sat"):
        row = run_isolated(path, v, args.time_limit, args.workers, args.seed)
        rows.append(row)
        print(" ".join(f"{c}={tables.fmt(row.get(c))}" for c in COLUMNS if c in row), flush=True)
        _write(rows, args.time_limit, f"machine: {machine()}", md_path, csv_path)
    print(f"{md_path}, {csv_path}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.start_rows:
        return run_start_rows(args)
    out = Path(args.out)
    md_path = output_path(out / "compare.md", args.force)
    csv_path = output_path(out / "compare.csv", args.force)
    png_path = output_path(out / "compare.png", args.force)
    rows = []
    note = f"machine: {machine()}"
    for b in args.benches:
        for v in args.solvers:
            row = run_isolated(tables.resolve(b), v, args.time_limit, args.workers, args.seed)
            rows.append(row)
            print(" ".join(f"{c}={tables.fmt(row.get(c))}" for c in COLUMNS if c in row), flush=True)
            _write(rows, args.time_limit, note, md_path, csv_path)  # after every run: nothing lost if stopped
    plot([r for r in rows if "solver" in r], args.time_limit, png_path)
    print(f"{md_path}, {csv_path}, {png_path}")
    return 0


def _write(rows: list[dict], time_limit: float, note: str, md_path: Path, csv_path: Path) -> None:
    md_path.write_text(markdown(rows, time_limit, note), encoding="utf-8")
    tables.write_csv(rows, COLUMNS, csv_path)
