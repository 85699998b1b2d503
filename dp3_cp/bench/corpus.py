"""``dp3 bench corpus``: a planner on every bench of the generality corpus (``instances/corpus/``), as a table.

One case (:func:`run_case`, a self-contained picklable function returning plain
data, so a sweep may fan cases out to other processes or machines) loads a bench,
runs ``dp3 check`` on it (:func:`dp3_cp.check.check_instance`), computes the lower
bound independently of the solver (:func:`dp3_cp.cp.bounds.lower_bound`, its own 20 s), and,
when the check finds nothing, solves it (``solve_cp`` or ``solve_search``) within
the time limit and puts the plan through :func:`dp3_cp.verify.verify`. Columns:
time to the first verified plan (s, from the solver's start, motion tables
included), TTC of the best plan by 10 s (from the run's history) and at the limit,
the bound, TTC / bound. A bench made infeasible on purpose counts as diagnosed
when the check reports problems, or the solver says INFEASIBLE with a diagnosis
naming a hole or a rig.

The sweep runs each case in a fresh process (its own memory and timings), killed
after ``2 * time limit + 120`` s, and prints each row as it finishes. Writes
``corpus.csv`` and ``corpus.json`` (rows, summary, command, machine, load) to
``--out``, never replacing files without ``--force``.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import queue
import re
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from ..cli.common import add_force, help_text, output_path
from . import tables

DEFAULT_CORPUS = tables.INSTANCES / "corpus"
BOUND_LIMIT_S = 20.0  #: time limit (s) of the lower bound's own solve (apart from the planner's limit)
COLUMNS = ("bench", "holes", "rigs", "expected", "status", "verified", "tables_s", "first_s", "ttc_10s", "ttc_s", "bound_s",
           "ratio", "wall_s", "diagnosed", "note")


def _by(history: list, t: float) -> float | None:
    vals = [ttc for (w, ttc, _) in history if w <= t and ttc is not None]
    return min(vals) if vals else None


def run_case(path: str, solver: str, time_limit: float, seed: int, cache_dir: str | None = None) -> dict[str, Any]:
    """One corpus bench: check, bound, solve, verify; the table row as plain data (see module docstring).
    ``cache_dir``: the motion oracle's table cache; the tables are then built or read before the solver's
    clock starts (``tables_s``). None: cold tables, built inside the time limit."""
    from ..check import check_instance
    from ..cp.bounds import lower_bound
    from ..generate import params_from_description
    from ..instance import load_instance
    from ..verify import verify

    inst = load_instance(path)
    ids = [t.id for t in inst.targets] + [r.id for r in inst.rigs]
    try:
        defect = params_from_description(inst.description, Path(path).name).infeasible
    except Exception:  # a hand-made bench in the corpus folder: expected feasible
        defect = ""
    row: dict[str, Any] = {"bench": inst.name, "holes": len(inst.targets), "rigs": len(inst.rigs),
                           "expected": "infeasible" if defect else "feasible", "defect": defect or None,
                           "solver": solver, "time_limit_s": time_limit, "seed": seed, "verified": False,
                           "diagnosed": None, "note": ""}
    problems = check_instance(inst)
    if problems:  # no plan exists, and no bound is needed
        row.update(status="CHECK", diagnosis=[str(p) for p in problems[:5]], diagnosed=True,
                   note=f"dp3 check: {problems[0]}", bound_s=None)
        return row
    t0 = time.monotonic()
    try:  # the assignment relaxation's CP-SAT needs more than its default 2 s on the large benches
        bound = lower_bound(inst, time_limit=BOUND_LIMIT_S)
    except TypeError:  # a lower_bound without that keyword
        bound = lower_bound(inst)
    row["bound_s"] = None if bound.infeasible else bound.ttc_s
    row["bound_wall_s"] = time.monotonic() - t0
    from ..motion.oracle import Oracle
    oracle = None
    if cache_dir:  # tables built (or read from the cache) before the solver's clock starts
        t0 = time.monotonic()
        oracle = Oracle(inst, cache_dir=cache_dir)
        for rig in inst.rigs:
            oracle.table(rig.id)
        row["tables_s"] = time.monotonic() - t0
    t0 = time.monotonic()
    if solver == "search":
        from ..search import solve_search
        res = solve_search(inst, time_limit=time_limit, seed=seed, oracle=oracle)
    else:
        from ..cp import solve_cp
        res = solve_cp(inst, time_limit=time_limit, seed=seed, oracle=oracle)
    row["wall_s"] = time.monotonic() - t0
    row["status"] = res.status
    row["diagnosis"] = list(res.diagnosis[:5])
    if res.plan is not None:
        bad = verify(inst, res.plan)
        row["verified"] = not bad
        row["violations"] = [str(v) for v in bad[:5]]
        if bad:
            row["note"] = f"plan fails verification: {bad[0]}"
    if row["verified"]:
        row.update(first_s=res.time_to_first_s, ttc_10s=_by(res.history, 10.0), ttc_s=res.ttc_s)
        if row["bound_s"]:
            row["ratio"] = res.ttc_s / row["bound_s"]
    if defect:
        names = re.compile(r"\b(" + "|".join(map(re.escape, ids)) + r")\b") if ids else None
        row["diagnosed"] = bool(res.status == "INFEASIBLE" and names is not None
                                and any(names.search(d) for d in res.diagnosis))
    elif not row["verified"] and not row["note"]:
        row["note"] = "; ".join(res.diagnosis[:2])[:200]
    return row


def _child(path: str, solver: str, limit: float, seed: int, cache_dir: str | None, q: Any) -> None:
    q.put(_case(path, solver=solver, time_limit=limit, seed=seed, cache_dir=cache_dir))


def _case(path: str, *, solver: str, time_limit: float, seed: int, cache_dir: str | None) -> dict[str, Any]:
    """One bench as a Dask task (:func:`run_case`; a failure becomes a row, the sweep goes on)."""
    try:
        return run_case(path, solver, time_limit, seed, cache_dir)
    except Exception as exc:
        return {"bench": Path(path).stem, "status": f"error: {type(exc).__name__}: {exc}", "verified": False}


def run_isolated(path: str, solver: str, limit: float, seed: int, timeout: float,
                 cache_dir: str | None = None) -> dict[str, Any]:
    """:func:`run_case` in a fresh process; killed (and reported as TIMEOUT) after ``timeout`` s."""
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(path, solver, limit, seed, cache_dir, q))
    p.start()
    try:
        row = q.get(timeout=timeout)
    except queue.Empty:
        p.kill()
        row = {"bench": Path(path).stem, "status": "TIMEOUT", "verified": False,
               "note": f"killed after {timeout:g} s"}
    p.join()
    return row


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Verified / feasible, diagnosed / infeasible, median and worst TTC / bound over the verified benches."""
    feas = [r for r in rows if r.get("expected", "feasible") == "feasible"]
    infeas = [r for r in rows if r.get("expected") == "infeasible"]
    ratios = [r["ratio"] for r in feas if r.get("ratio") is not None]
    return {"feasible": len(feas), "verified": sum(bool(r.get("verified")) for r in feas),
            "infeasible": len(infeas), "diagnosed": sum(bool(r.get("diagnosed")) for r in infeas),
            "median_ratio": statistics.median(ratios) if ratios else None,
            "worst_ratio": max(ratios) if ratios else None,
            "not_verified": [r["bench"] for r in feas if not r.get("verified")],
            "not_diagnosed": [r["bench"] for r in infeas if not r.get("diagnosed")]}


def summary_line(s: dict[str, Any]) -> str:
    def f(v: float | None) -> str:
        return "-" if v is None else f"{v:.3f}"
    return (f"verified {s['verified']}/{s['feasible']} feasible, infeasible diagnosed {s['diagnosed']}/"
            f"{s['infeasible']}, TTC/bound median {f(s['median_ratio'])} worst {f(s['worst_ratio'])}")


def cases(folder: str | Path, only: list[str] | None = None) -> list[Path]:
    """The bench files of a corpus folder (every ``*.json`` but ``index.json``), by name; ``only``: these names."""
    from ..errors import InputError, Problem
    files = sorted(q for q in Path(folder).glob("*.json") if q.name != "index.json")
    if not files:
        raise InputError(Problem("command line", "--corpus", f"no bench files (*.json) in {folder}"))
    if only:
        want = set(only)
        files = [q for q in files if q.stem in want]
        missing = want - {q.stem for q in files}
        if missing:
            raise InputError(Problem("command line", "--only", f"no bench {', '.join(sorted(missing))} in {folder}"))
    return files


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("corpus", help="a planner on the generality corpus (verified plans, TTC / bound)",
                       description=help_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--solver", choices=("cp", "search"), default="cp")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S", help="per bench (default 60)")
    p.add_argument("--corpus", default=str(DEFAULT_CORPUS), metavar="DIR", help="corpus folder (instances/corpus)")
    p.add_argument("--only", metavar="NAME[,NAME...]", help="only these benches (file stems)")
    p.add_argument("--seed", type=int, default=0, metavar="N")
    p.add_argument("--timeout", type=float, metavar="S",
                   help="kill a bench's process after this long (default 2 * time limit + 120)")
    p.add_argument("--cache-dir", metavar="DIR",
                   help="motion oracle table cache: tables built or read before the clock starts (tables_s); "
                        "default: none, cold tables inside the time limit")
    p.add_argument("--smallest-first", action="store_true", help="run the benches in order of hole count")
    p.add_argument("--workers", type=int, default=1, metavar="K",
                   help="benches solved at once on a local Dask cluster of K processes (default 1: one after "
                        "another, each in a fresh process killed at --timeout)")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="send the benches to a running Dask cluster instead (see docs/ROBUST.md)")
    p.add_argument("--out", default="out/bench", metavar="DIR", help="folder for corpus.csv and corpus.json")
    add_force(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    csv_path = output_path(Path(args.out) / "corpus.csv", args.force)
    json_path = output_path(Path(args.out) / "corpus.json", args.force)
    files = cases(args.corpus, [s.strip() for s in args.only.split(",")] if args.only else None)
    if args.smallest_first:
        files.sort(key=_holes)
    timeout = args.timeout or 2 * args.time_limit + 120.0
    from ..corpus import load_index
    index = {e["file"]: e for e in load_index(args.corpus)}
    rows: list[dict[str, Any]] = []
    t0 = time.monotonic()

    def finish(f: Path, row: dict[str, Any]) -> None:
        for key in ("holes", "rigs", "expected"):  # a killed case has only its name: the index knows the rest
            if row.get(key) is None and f.name in index:
                row[key] = index[f.name][key]
        row["load_average"] = os.getloadavg()[0]
        rows.append(row)
        print(f"bench {len(rows)}/{len(files)} " + " | ".join(f"{c}={tables.fmt(row.get(c))}" for c in COLUMNS),
              flush=True)
        _write(rows, args, csv_path, json_path, time.monotonic() - t0, done=len(rows) == len(files))

    if args.workers > 1 or args.scheduler:  # one bench per task on Dask (dp3_cp.fanout)
        from .. import fanout
        got = fanout.map(_case, [str(f) for f in files], scheduler=args.scheduler, workers=args.workers,
                         shared={"solver": args.solver, "time_limit": args.time_limit, "seed": args.seed,
                                 "cache_dir": args.cache_dir},
                         progress=lambda done, total, i, res, err: finish(
                             files[i], res if res is not None else {"bench": files[i].stem, "verified": False,
                                                                    "status": f"error: {err}"}))
        if got.interrupted:
            print(f"interrupted: {sum(got.done)} of {len(files)} benches done", file=sys.stderr)
    else:
        for f in files:
            finish(f, run_isolated(str(f), args.solver, args.time_limit, args.seed, timeout, args.cache_dir))
    print(tables.markdown(rows, COLUMNS))
    print(summary_line(summary(rows)))
    print(f"{csv_path}, {json_path}")
    return 0


def _holes(path: Path) -> int:
    try:
        return len(json.loads(path.read_text(encoding="utf-8")).get("targets", []))
    except (OSError, ValueError):
        return 0


def _write(rows: list[dict[str, Any]], args: argparse.Namespace, csv_path: Path, json_path: Path, wall: float,
           done: bool) -> None:
    doc = {"command": " ".join(["dp3"] + sys.argv[1:]), "solver": args.solver, "time_limit_s": args.time_limit,
           "seed": args.seed, "corpus": str(args.corpus), "machine": tables.machine(), "complete": done,
           "load_average": os.getloadavg(), "sweep_wall_s": wall, "summary": summary(rows), "rows": rows}
    tables.write_csv(rows, COLUMNS, csv_path)
    json_path.write_text(json.dumps(doc, indent=1, default=str) + "\n", encoding="utf-8")
