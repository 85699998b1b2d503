"""dp3 solve: plan a bench and write a plan that dp3 verify accepts.

Solvers: cp (CP-SAT with the lazy motion loop, the default) and search (the
heuristic meta-CSP search of Mansouri et al. 2016).

The time limit counts everything, the motion oracle's tables included
(--cache-dir keeps them between runs). Progress (incumbent, bound, gap, lazy
iteration) goes to stderr while it runs, the summary to stdout.

Exit codes: 0 a verified plan; 2 invalid input; 3 the bench is infeasible (the
reasons are named); 4 no verified plan within the time limit; 5 an output file
exists and --force was not given.
"""
from __future__ import annotations

import argparse
import math
import sys
from typing import Callable

from ..cp.solve import solve_cp
from ..search.solve import search_solver
from ..errors import ExitCode, InfeasibleError
from ..instance import load_instance
from ..plan import save_plan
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
    p.add_argument("--workers", type=int, default=2, metavar="N", help="CP-SAT worker threads (default 2)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("-o", "--output", metavar="PLAN.json", help="write the plan (dp3-plan/1) here")
    p.add_argument("--plot", metavar="FILE.png", help="draw the plan over the bench to this image")
    p.add_argument("--cache-dir", metavar="DIR", help="keep the motion oracle's tables in this folder between runs")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    p.add_argument("--no-patterns", action="store_true", help="search: plan without the sequence patterns")
    p.add_argument("--target-ttc", type=float, metavar="S",
                   help="cp: stop as soon as a verified plan with a TTC of at most S seconds is found")
    p.add_argument("--first", action="store_true",
                   help="cp: stop at the first verified plan (the search always does)")
    add_force(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.time_limit <= 0:
        print(f"error: --time-limit: expected a positive number of seconds, got {args.time_limit:g}",
              file=sys.stderr)
        return int(ExitCode.INVALID_INPUT)
    if args.workers < 1:
        print(f"error: --workers: expected at least 1, got {args.workers}", file=sys.stderr)
        return int(ExitCode.INVALID_INPUT)
    out = output_path(args.output, args.force) if args.output else None
    pic = output_path(args.plot, args.force) if args.plot else None
    inst = load_instance(args.instance)

    def log(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    extra: dict = {"patterns": not args.no_patterns} if args.solver == "search" else {}
    if args.solver == "cp" and (args.first or args.target_ttc is not None):
        extra["target_ttc_s"] = math.inf if args.first else args.target_ttc
    if args.cache_dir:
        from ..motion.oracle import Oracle

        extra["oracle"] = Oracle(inst, cache_dir=args.cache_dir)
    res = SOLVERS[args.solver](inst, time_limit=args.time_limit, workers=args.workers, seed=args.seed,
                               log=None if args.quiet else log, **extra)
    print(res.summary())
    if res.status == INFEASIBLE:
        raise InfeasibleError([f"{args.instance}: {d}" for d in res.diagnosis])
    if res.plan is None:
        print(f"no verified plan within {args.time_limit:g} s", file=sys.stderr)
        return int(ExitCode.NO_PLAN)
    if out is not None:
        save_plan(res.plan, out, overwrite=True)
        print(f"{out}: plan of {inst.name}, TTC {res.ttc_s:.1f} s")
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
