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
DEFAULT_CORPUS = tables.INSTANCES / "corpus"  #: the generality corpus (dp3 generate --corpus)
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
    return (f"Time limit {time_limit:g} s per run; {note}\n\n" + tables.markdown(rows, COLUMNS)
            + "\n" + table1(rows))


def plot(rows: list[dict], time_limit: float, path: Path) -> None:
    """Bar chart of the time to the first verified plan (s) per bench and solver, to ``path``
    (:func:`dp3_cp.plotting.compare.plot_first_plan`)."""
    from ..plotting.compare import plot_first_plan  # (matplotlib: imported when a plot is asked for)
    _save(lambda ax: plot_first_plan(rows, time_limit, ax=ax), path)


def _save(draw, path: Path, size: tuple[float, float] = (7, 4)) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=size)
    draw(ax)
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
    p.add_argument("--corpus", nargs="?", const=str(DEFAULT_CORPUS), default=None, metavar="DIR",
                   help="run the search and CP-SAT on every bench of a corpus folder instead "
                        f"(default {DEFAULT_CORPUS.relative_to(tables.INSTANCES.parent)}); "
                        "compare_corpus.md/.csv")
    p.add_argument("--plot", metavar="FILE", help="with --corpus: write the TTC ratio against holes to FILE")
    p.add_argument("--jobs", type=int, default=1, metavar="K",
                   help="with --corpus: benches run at once on a local Dask cluster of K processes (default 1: "
                        "one after the other, each solver in a fresh process)")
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
    if args.corpus is not None:
        return run_corpus(args)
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


# --------------------------------------------------------------------------------------------
# The paper's Table 1 beside ours
# --------------------------------------------------------------------------------------------

PAPER_MACHINE = "3.40 GHz x 4 Intel i7-3770M, 8 GB (Mansouri et al. 2016, section 7)"
#: the paper's Table 1: targets -> minutes to the first plan without / with sequence patterns
#: (None: 60 min timeout)
PAPER_TABLE1 = {27: (8.68, 0.21), 53: (None, 0.6), 76: (None, 2.14)}


def table1(rows: list[dict]) -> str:
    """The paper's Table 1 (time to the first plan, with and without sequence patterns) beside
    ours: the search rows of benches of 27, 53 and 76 holes in ``rows`` (time limit, not the
    paper's 60 min, where none was found)."""
    def ours(holes: int, variant: str) -> str:
        r = next((r for r in rows if r.get("holes") == holes and r.get("solver") == variant
                  and str(r.get("bench", "")).startswith("bench")), None)
        if r is None:
            return "not run"
        return "no plan" if r.get("first_s") is None else f"{r['first_s'] / 60:.2f} min"

    def paper(v: float | None) -> str:
        return "timeout (60 min)" if v is None else f"{v:g} min"

    out = ["Paper's Table 1 (time to the first plan) beside ours", "",
           "| targets | paper w/o sp | paper w sp | ours w/o sp | ours w sp |", "|---|---|---|---|---|"]
    for n, (wo, w) in PAPER_TABLE1.items():
        out.append(f"| {n} | {paper(wo)} | {paper(w)} | {ours(n, 'search')} | {ours(n, 'search+patterns')} |")
    out += ["", f"Paper: {PAPER_MACHINE}. Ours: {machine()}.", ""]
    return "\n".join(out)


# --------------------------------------------------------------------------------------------
# --corpus: both solvers on every bench of a folder
# --------------------------------------------------------------------------------------------

CORPUS_COLUMNS = ("bench", "holes", "rigs", "expected", "search_status", "search_first_s", "search_ttc_s",
                  "cp_status", "cp_first_s", "cp_ttc_s", "ratio_cp_search", "bound_s", "search_note")


def corpus_benches(folder: Path) -> list[tuple[Path, str]]:
    """The bench files of a corpus folder, each with its expected outcome ("feasible",
    "infeasible" or "" when the folder has no ``index.json`` saying so), sorted by name."""
    import json

    expected: dict[str, str] = {}
    index = folder / "index.json"
    if index.is_file():
        doc = json.loads(index.read_text(encoding="utf-8"))
        expected = {b["file"]: str(b.get("expected", "")) for b in doc.get("benches", [])}
    files = sorted(f for f in folder.glob("*.json") if f.name != "index.json")
    return [(f, expected.get(f.name, "")) for f in files]


def run_solver(path: str, solver: str, time_limit: float, workers: int, seed: int) -> dict:
    """One solver ("search" or "cp-sat") on one bench (in this process): status, first plan
    time, TTC and the search's first diagnosis line; the plan verified."""
    from ..instance import load_instance
    from ..verify import verify

    inst = load_instance(path)
    if solver == "cp-sat":
        from .. import solve_cp
        res = solve_cp(inst, time_limit=time_limit, workers=workers, seed=seed)
    else:
        from .. import solve_search
        res = solve_search(inst, time_limit=time_limit, seed=seed)
    if res.plan is not None and verify(inst, res.plan):
        return {"status": "PLAN FAILS VERIFY", "first_s": None, "ttc_s": None, "note": ""}
    note = "" if res.plan is not None else "; ".join(res.diagnosis[:2])
    return {"status": res.status, "first_s": res.time_to_first_s, "ttc_s": res.ttc_s, "note": note}


def bound_of(path: str) -> float | None:
    """The lower bound of a bench (:func:`dp3_cp.cp.bounds.lower_bound`, s)."""
    from ..cp.bounds import lower_bound
    from ..instance import load_instance

    return float(lower_bound(load_instance(path)).ttc_s)


def corpus_row(path: Path, expected: str, time_limit: float, workers: int, seed: int,
               isolated: bool = True) -> dict:
    """The table row of one corpus bench: both solvers and the bound, each in a fresh process
    (``isolated``; in this process otherwise, as in a Dask worker, which may not start any)."""
    from ..errors import InputError
    from ..instance import load_instance

    def call(fn, call_args: tuple) -> dict:
        return tables.run_isolated(fn, call_args, {}) if isolated else fn(*call_args)

    row: dict = {"bench": path.stem, "expected": expected}
    try:
        inst = load_instance(path)
    except InputError as exc:
        return {**row, "search_status": "invalid", "cp_status": "invalid", "search_note": str(exc)[:120]}
    row.update(holes=len(inst.targets), rigs=len(inst.rigs))
    for solver, key in (("search", "search"), ("cp-sat", "cp")):
        got = call(run_solver, (str(path), solver, time_limit, workers, seed))
        row[f"{key}_status"] = got.get("status")
        row[f"{key}_first_s"], row[f"{key}_ttc_s"] = got.get("first_s"), got.get("ttc_s")
        if key == "search":
            row["search_note"] = got.get("note", "")
    row["bound_s"] = call(_bound_row, (str(path),)).get("bound_s")
    if row.get("cp_ttc_s") and row.get("search_ttc_s"):
        row["ratio_cp_search"] = round(row["cp_ttc_s"] / row["search_ttc_s"], 3)
    return row


def _bound_row(path: str) -> dict:
    return {"bound_s": bound_of(path)}


def _corpus_task(path: str, *, expected: dict[str, str], time_limit: float, threads: int, seed: int) -> dict:
    """:func:`corpus_row` of one bench as a Dask task (:mod:`dp3_cp.fanout`); ``expected``: path ->
    expected outcome, ``threads``: CP-SAT's workers (Dask's task calls take ``workers`` for themselves)."""
    return corpus_row(Path(path), expected.get(path, ""), time_limit, threads, seed, isolated=False)


def corpus_markdown(rows: list[dict], time_limit: float, folder: Path, jobs: int = 1) -> str:
    """The corpus table, a summary line (verified plans per solver on the feasible benches) and
    the paper's Table 1 with the machine (and how many benches ran at once, ``jobs``)."""
    feasible = [r for r in rows if r.get("expected") != "infeasible"]
    planned = {k: sum(1 for r in feasible if r.get(f"{k}_ttc_s")) for k in ("search", "cp")}
    ratios = sorted(r["ratio_cp_search"] for r in rows if r.get("ratio_cp_search"))
    median = f"{ratios[len(ratios) // 2]:.3f}" if ratios else "-"
    at_once = f"; {jobs} benches at a time" if jobs > 1 else ""
    head = (f"Corpus {folder}, {len(rows)} benches; time limit {time_limit:g} s per solver and bench{at_once}; "
            f"machine: {machine()}\n\nVerified plans on the {len(feasible)} benches not infeasible on purpose: "
            f"search {planned['search']}, CP-SAT {planned['cp']}; median TTC ratio CP-SAT / search {median} "
            f"over the {len(ratios)} benches both planned.\n\n")
    return head + tables.markdown(rows, CORPUS_COLUMNS) + "\n" + table1(rows)


def run_corpus(args: argparse.Namespace) -> int:
    """``dp3 bench compare --corpus [DIR]``."""
    from ..errors import InputError, Problem

    folder = Path(args.corpus)
    benches = corpus_benches(folder) if folder.is_dir() else []
    if not benches:
        raise InputError(Problem("command line", "--corpus", f"expected a folder of bench files, got {folder}"))
    out = Path(args.out)
    md_path = output_path(out / "compare_corpus.md", args.force)
    csv_path = output_path(out / "compare_corpus.csv", args.force)
    png_path = output_path(Path(args.plot), args.force) if args.plot else None
    rows: list[dict] = []

    def finish(row: dict) -> None:
        rows.append(row)
        rows.sort(key=lambda r: r["bench"])
        print(" ".join(f"{c}={tables.fmt(row.get(c))}" for c in CORPUS_COLUMNS[:-1]), flush=True)
        md_path.write_text(corpus_markdown(rows, args.time_limit, folder, args.jobs), encoding="utf-8")
        tables.write_csv(rows, CORPUS_COLUMNS, csv_path)

    if args.jobs > 1:  # benches fanned out on a local Dask cluster (dp3_cp.fanout), each task both solvers
        from .. import fanout
        fanout.map(_corpus_task, [str(path) for path, _ in benches], workers=args.jobs,
                   shared={"expected": {str(path): e for path, e in benches}, "time_limit": args.time_limit,
                           "threads": args.workers, "seed": args.seed},
                   progress=lambda done, total, i, res, err: finish(
                       res if res is not None else {"bench": benches[i][0].stem, "expected": benches[i][1],
                                                    "search_status": f"error: {err}", "cp_status": "-"}))
    else:
        for path, expected in benches:
            finish(corpus_row(path, expected, args.time_limit, args.workers, args.seed))
    if png_path is not None:
        from ..plotting.compare import plot_ttc_ratio
        plot_rows = [{"holes": r.get("holes"), "cp_ttc_s": r.get("cp_ttc_s"), "search_ttc_s": r.get("search_ttc_s"),
                      "bound_s": r.get("bound_s")} for r in rows if r.get("holes")]
        _save(lambda ax: plot_ttc_ratio(plot_rows, ax=ax, title=f"CP-SAT / search at {args.time_limit:g} s, "
                                                               f"{folder.name}"), png_path)
    print(", ".join(str(p) for p in (md_path, csv_path, png_path) if p is not None))
    return 0
