"""dp3 solve: plan a bench and write a plan that dp3 verify accepts.

Solvers: cp (CP-SAT with the lazy motion loop, the default) and search (the
heuristic meta-CSP search of Mansouri et al. 2016).

The time limit counts everything, the motion oracle's tables included
(--cache-dir keeps them between runs). While it runs, stderr shows a progress
bar of the motion tables, then one status line (elapsed time, best verified
TTC, lower bound, gap, time of the last improvement); on a terminal they are
redrawn in place, elsewhere (CI, notebooks, a pipe) a line is printed at each
improvement and every few seconds. The summary goes to stdout. -v shows the
solver's detailed log on stderr, --log FILE writes it to a file.

Exit codes: 0 a verified plan; 2 invalid input; 3 the bench is infeasible (the
reasons are named); 4 no verified plan within the time limit; 5 an output file
exists and --force was not given.
"""
from __future__ import annotations

import argparse
import dataclasses
import inspect
import math
import re
import sys
from typing import IO, Callable

from ..cp.solve import solve_cp
from ..search.solve import search_solver
from ..errors import ExitCode, InfeasibleError
from ..instance import load_instance
from ..plan import save_plan
from ..progress import SolveStatus
from ..result import INFEASIBLE, Result
from .common import add_force, output_path

#: solver name -> solver function ``f(instance, time_limit=, workers=, seed=, log=, oracle=) -> Result``
SOLVERS: dict[str, Callable[..., Result]] = {"cp": solve_cp, "search": search_solver}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("solve", help="plan a bench (CP-SAT with the lazy motion loop)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("instance", help="instance file (dp3-instance/1)")
    p.add_argument("--solver", choices=sorted(SOLVERS), default="cp", help="solver (default cp)")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S", help="wall-time limit in s (default 60)")
    p.add_argument("--workers", type=int, default=2, metavar="N", help="CP-SAT worker threads, and processes that build the motion tables (default 2)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("-o", "--output", metavar="PLAN.json", help="write the plan (dp3-plan/1) here")
    p.add_argument("--plot", metavar="FILE.png", help="draw the plan over the bench to this image")
    p.add_argument("--cache-dir", metavar="DIR", help="keep the motion oracle's tables in this folder between runs")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or status line")
    p.add_argument("-v", "--verbose", action="store_true", help="show the solver's detailed log on stderr")
    p.add_argument("--log", metavar="FILE", help="write the solver's detailed log to this file")
    p.add_argument("--no-patterns", action="store_true", help="search: plan without the sequence patterns")
    p.add_argument("--direction", choices=("both", "forward", "backward"), default="both",
                   help="search: grow the hole order forward (without breaks, then with them), backward, "
                        "or forward for half the time limit and then backward (default both; docs/SEARCH.md)")
    p.add_argument("--target-ttc", type=float, metavar="S",
                   help="cp: stop as soon as a verified plan with a TTC of at most S seconds is found")
    p.add_argument("--first", action="store_true",
                   help="cp: stop at the first verified plan (the search always does)")
    p.add_argument("--pool", type=int, default=1, metavar="K",
                   help="cp: keep the K best distinct verified plans and write them beside -o as "
                        "PLAN.pool1.json ... (best first), e.g. for dp3 robust --pick p90")
    add_force(p)
    p.set_defaults(func=run)


def accepts(fn: Callable, name: str) -> bool:
    """True when ``fn`` takes a keyword argument ``name`` (hooks other versions of a solver may lack)."""
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    return name in params  # not **kwargs: a wrapper may pass them on to a function without the hook


def run(args: argparse.Namespace) -> int:
    if args.time_limit <= 0:
        print(f"error: --time-limit: expected a positive number of seconds, got {args.time_limit:g}",
              file=sys.stderr)
        return int(ExitCode.INVALID_INPUT)
    if args.workers < 1:
        print(f"error: --workers: expected at least 1, got {args.workers}", file=sys.stderr)
        return int(ExitCode.INVALID_INPUT)
    out = output_path(args.output, args.force) if args.output else None
    if args.pool > 1 and out is None:
        print("error: --pool: give -o PLAN.json too (the pool is written beside it)", file=sys.stderr)
        return int(ExitCode.INVALID_INPUT)
    for k in range(1, args.pool + 1 if args.pool > 1 else 1):  # refuse before solving, not after
        output_path(str(pool_path(out, k)), args.force)
    pic = output_path(args.plot, args.force) if args.plot else None
    log_file = output_path(args.log, args.force).open("w", encoding="utf-8") if args.log else None
    try:
        return _run(args, out, pic, log_file)
    finally:
        if log_file is not None:
            log_file.close()


def _run(args: argparse.Namespace, out, pic, log_file: IO[str] | None) -> int:
    inst = load_instance(args.instance)
    solver = SOLVERS[args.solver]
    status = None if args.quiet else SolveStatus(time_limit_s=args.time_limit)

    def log(line: str) -> None:
        if log_file is not None:
            print(line, file=log_file, flush=True)
        if args.verbose:
            if status is not None:
                status.write(line)
            else:
                print(line, file=sys.stderr, flush=True)

    extra: dict = {"patterns": not args.no_patterns, "direction": args.direction} if args.solver == "search" else {}
    if args.solver == "cp" and (args.first or args.target_ttc is not None):
        extra["target_ttc_s"] = math.inf if args.first else args.target_ttc
    if args.solver == "cp" and args.pool > 1:
        extra["pool"] = args.pool
    from ..motion.oracle import Oracle

    if status is not None and accepts(Oracle, "progress"):
        extra["oracle"] = Oracle(inst, cache_dir=args.cache_dir, progress=status.tables, workers=args.workers)
    elif args.cache_dir:
        extra["oracle"] = Oracle(inst, cache_dir=args.cache_dir, workers=args.workers)
    if status is not None and accepts(solver, "progress"):
        extra["progress"] = status
    elif status is not None:
        n, m = len(inst.targets), len(inst.rigs)
        status.write(f"solving {inst.name} ({n} hole{'s' if n != 1 else ''}, {m} rig{'s' if m != 1 else ''}) "
                     f"for at most {args.time_limit:g} s ...")
    try:
        res = solver(inst, time_limit=args.time_limit, workers=args.workers, seed=args.seed,
                     log=log if (args.verbose or log_file is not None) else None, **extra)
    finally:
        if status is not None:
            status.close()
    # without a plan the reasons are printed once, by the error (infeasible) or with the advice (no plan)
    print((res if res.plan is not None else dataclasses.replace(res, diagnosis=[])).summary())
    if res.status == INFEASIBLE:
        raise InfeasibleError([f"{args.instance}: {d}" for d in res.diagnosis])
    if res.plan is None:
        for line in no_plan_advice(args, inst, res):
            print(line, file=sys.stderr)
        return int(ExitCode.NO_PLAN)
    if out is not None:
        save_plan(res.plan, out, overwrite=True)
        print(f"{out}: plan of {inst.name}, TTC {res.ttc_s:.1f} s")
        for k, plan in enumerate(res.pool if args.pool > 1 else [], start=1):
            path = pool_path(out, k)
            save_plan(plan, path, overwrite=True)
            print(f"{path}: plan {k} of the pool, TTC {plan.ttc_s:.1f} s")
    if pic is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..plotting.bench import plot_plan

        ax = plot_plan(inst, res.plan)
        ax.figure.tight_layout()
        ax.figure.savefig(pic, dpi=150, bbox_inches="tight")
        plt.close(ax.figure)
        print(f"{pic}: picture of the plan")
    return int(ExitCode.OK)


def pool_path(out, k: int):
    """Where plan ``k`` (1: the best) of the pool is written beside the plan file ``out``."""
    from pathlib import Path
    out = Path(out)
    return out.with_name(f"{out.stem}.pool{k}{out.suffix}")


def _named(ids, text: str) -> list[str]:
    return [i for i in ids if re.search(rf"(?<![\w-]){re.escape(i)}(?![\w-])", text)]


def no_plan_advice(args: argparse.Namespace, inst, res: Result) -> list[str]:
    """What a planner reads when no plan was found (exit 4): why, in the solver's words, and what to try."""
    lines = [f"No plan that passes every rule was found for {inst.name} within {args.time_limit:g} s."]
    if res.diagnosis:
        lines.append("Why:")
        lines += [f"  {d}" for d in res.diagnosis]
    text = " ".join(res.diagnosis)
    holes = _named([t.id for t in inst.targets], text)
    rigs = _named([r.id for r in inst.rigs], text)
    tables_s = res.stats.get("tables_s")
    lines.append("What to try:")
    longer = max(4 * args.time_limit, 120.0)
    tip = f"  - give it more time, e.g. --time-limit {longer:g}"
    if isinstance(tables_s, (int, float)) and tables_s > 0.25 * args.time_limit:
        keep = ("they are kept in " + args.cache_dir + " for the next run" if args.cache_dir
                else "--cache-dir DIR keeps them for the next run")
        tip += f" (building the motion tables took {tables_s:.0f} s of the {args.time_limit:g} s; {keep})"
    lines.append(tip)
    if holes:
        shown = ", ".join(holes[:8]) + (", ..." if len(holes) > 8 else "")
        lines.append(f"  - check the holes named above ({shown}): dp3 path {args.instance} --from "
                     f"{holes[0]}:0 --fan -o fan.png draws every motion out of one; a hole close to the "
                     "geofence, an obstacle or another rig's row may need its fence moved or to be dropped")
    if rigs:
        lines.append(f"  - the rigs named above ({', '.join(rigs)}): their start poses, park poses and "
                     "allowed holes decide which holes they can reach")
    other = "search" if args.solver == "cp" else "cp"
    lines.append(f"  - dp3 check {args.instance} for the bench's geometry; --solver {other} tries the other planner")
    return lines
