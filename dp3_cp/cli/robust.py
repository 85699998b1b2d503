"""``dp3 robust INSTANCE PLAN [PLAN ...] --runs N --seed S``: the spread of each plan's executed TTC.

Runs every plan N times in the 1 Hz simulator, run k with seed S + k for every
plan (the same rock, stops and breakdowns for each plan), each run under
contingencies drawn from the stated distributions:

  --drill-cv C      drilling time per hole x lognormal factor, mean 1, coefficient of variation C
  --tram-cv C       driving times per move x max(1, lognormal factor with mean 1, CV C)
  --stop-rate R     unplanned stops per rig-hour (Poisson), each lasting a lognormal time with
                    mean --stop-mean (s) and CV --stop-cv
  --breakdown-rate R  breakdowns per rig-hour (exponential time to failure within the rig's
                    planned work); its holes are re-planned for the other rigs

Every executed run goes through the verifier; a run that breaks a rule, stalls
or crashes is counted and named (exit 1), never dropped. Per plan it prints
the nominal TTC, mean, P50, P90 and P99 of the executed TTC, the share of runs
that needed a re-plan, each rig's idle share and the rig most often critical
(parked last). The runs fan out on Dask: by default an in-process local cluster
sized to the machine; --workers 1 runs them here one after the other;
--scheduler tcp://HOST:8786 sends them to a running cluster (docs/ROBUST.md).
Ctrl-C stops the runs and prints the statistics of those that finished (exit 130).
--pick p90 -o best.json writes the plan with the smallest P90 among the plans
without a failed run.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from pathlib import Path

from ..errors import ExitCode, InputError, Problem
from ..fanout import Progress
from ..instance import load_instance
from ..plan import load_plan, save_plan
from ..robust.run import RunOptions
from ..robust.scenarios import Uncertainty
from ..robust.stats import PICK_KEYS, PlanStats, format_table, pick
from ..robust.sweep import items_for, run_all, summarise
from ..verify import verify
from .common import add_force, help_text, output_path

REPORT_FORMAT = "dp3-robust/1"


def add_uncertainty(p: argparse.ArgumentParser) -> None:
    """The options of the scenario distributions and of the fan-out (shared with ``dp3 bench robust``)."""
    g = p.add_argument_group("scenario distributions")
    g.add_argument("--drill-cv", type=float, default=0.0, help="CV of the lognormal drilling-time factor (default 0)")
    g.add_argument("--tram-cv", type=float, default=0.0, help="CV of the tramming slowdown factor (default 0)")
    g.add_argument("--stop-rate", type=float, default=0.0, help="unplanned stops per rig-hour (default 0)")
    g.add_argument("--stop-mean", type=float, default=900.0, help="mean stop duration, s (default 900)")
    g.add_argument("--stop-cv", type=float, default=1.0, help="CV of the lognormal stop duration (default 1)")
    g.add_argument("--breakdown-rate", type=float, default=0.0, help="breakdowns per rig-hour (default 0)")
    g.add_argument("--horizon", type=float, default=2.0,
                   help="stops are drawn over this many times the plan's nominal TTC (default 2)")
    g.add_argument("--no-replan", action="store_true", help="do not re-plan the holes of a broken-down rig")
    g.add_argument("--replan-time-limit", type=float, default=10.0, help="s per re-plan (default 10)")
    g.add_argument("--replan-solver", choices=("cp", "search"), default="cp", help="re-planner (default cp)")
    g.add_argument("--cache-dir", help="motion-table cache of the re-plans (shared by the workers; on a "
                                       "cluster, a directory every worker can read and write)")
    f = p.add_argument_group("fan-out (Dask distributed)")
    f.add_argument("--scheduler", metavar="tcp://HOST:8786", help="send the runs to this running Dask scheduler")
    f.add_argument("--workers", type=int, default=None,
                   help="size of the local Dask cluster (default: the machine's cores; 1: serial, no Dask)")
    f.add_argument("--retries", type=int, default=2, help="re-tries of a run whose task fails (default 2)")


def options_from(args: argparse.Namespace) -> RunOptions:
    """The run options of the command line (values checked: InputError names the option)."""
    unc = Uncertainty(args.drill_cv, args.tram_cv, args.stop_rate, args.stop_mean, args.stop_cv,
                      args.breakdown_rate, args.horizon).check()
    if not args.replan_time_limit > 0:
        raise InputError(Problem("--replan-time-limit", "", f"expected a positive number, got "
                                                            f"{args.replan_time_limit:g}"))
    if args.workers is not None and args.workers < 1:
        raise InputError(Problem("--workers", str(args.workers), "expected a positive number of workers"))
    if args.retries < 0:
        raise InputError(Problem("--retries", str(args.retries), "expected a non-negative number"))
    cache = str(Path(args.cache_dir).resolve()) if args.cache_dir else None
    return RunOptions(unc, not args.no_replan, args.replan_time_limit, args.replan_solver, cache)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robust", help="executed-TTC spread of plans under uncertain drilling, stops, breakdowns",
                       description=help_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("instance", help="dp3-instance/1 file")
    p.add_argument("plans", nargs="+", metavar="PLAN", help="dp3-plan/1 files to compare")
    p.add_argument("--runs", type=int, default=100, help="runs per plan (default 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first run (run k: seed + k; default 0)")
    add_uncertainty(p)
    p.add_argument("--plot", metavar="FILE.png", help="histogram and CDF of the executed TTCs, plans overlaid")
    p.add_argument("--report", metavar="FILE", help="write the statistics: .json (with every run) or .csv "
                                                    "(one row per plan)")
    p.add_argument("--pick", choices=PICK_KEYS, help="with -o: write the plan with the smallest statistic")
    p.add_argument("-o", "--output", help="the picked plan (dp3-plan/1; --pick p90 by default)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    add_force(p)
    p.set_defaults(func=run)


def load_plans(instance, paths: list[str]) -> tuple[list, list[str]]:
    """The plans (checked against the instance; a plan breaking a rule is warned about) and their labels."""
    plans = []
    for path in paths:
        plan = load_plan(path)
        if plan.instance != instance.name:
            raise InputError(Problem(path, "instance", f"the plan is for {plan.instance!r}, the instance file "
                                                       f"is {instance.name!r}"))
        problems = verify(instance, plan)
        if problems:
            print(f"warning: {path}: the plan breaks {len(problems)} rule(s); first: {problems[0]}",
                  file=sys.stderr)
        plans.append(plan)
    stems = [Path(p).stem for p in paths]
    labels = stems if len(set(stems)) == len(stems) else list(paths)
    if len(set(labels)) < len(labels):  # the same file twice: numbered
        labels = [f"{lab}#{k + 1}" for k, lab in enumerate(labels)]
    return plans, labels


def describe(labels: list[str]):
    """A few words on one run record (for the progress lines)."""
    def text(rec: dict) -> str:
        head = f"{labels[rec['plan']]} seed {rec['seed']}"
        if rec["ok"]:
            return f"{head}: TTC {rec['ttc_s'] / 60.0:.1f} min" + (" (re-planned)" if rec["replanned"] else "")
        return f"{head}: FAILED ({rec['failure']})"
    return text


def run(args: argparse.Namespace) -> int:
    instance = load_instance(args.instance)
    if args.runs < 1:
        raise InputError(Problem("--runs", str(args.runs), "expected a positive number of runs"))
    options = options_from(args)
    if args.pick and not args.output:
        raise InputError(Problem("--pick", args.pick, "give the file to write the picked plan to with -o"))
    for out in (args.plot, args.report, args.output):
        if out:
            output_path(out, args.force)
    if args.report and Path(args.report).suffix.lower() not in (".json", ".csv"):
        raise InputError(Problem("--report", args.report, "expected a .json or .csv file name"))
    plans, labels = load_plans(instance, args.plans)
    items = items_for(len(plans), args.runs, args.seed)
    progress = None if args.quiet else Progress("runs", describe(labels))
    records, res = run_all(instance, plans, items, options, scheduler=args.scheduler, workers=args.workers,
                           retries=args.retries, progress=progress)
    if progress and res.interrupted:
        progress.end()
    stats = summarise(labels, plans, records)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{len(records)} of {len(items)} runs in {res.wall_s:.1f} s on {res.where} (load {load:.1f}); "
          f"{json.dumps(options.uncertainty.to_json())}")
    for line in format_table(stats):
        print(line)
    if args.report:
        write_report(args.report, instance.name, args.plans, stats, records, options, res, args.runs, args.seed)
    if args.plot:
        plot_file(args.plot, instance.name, stats, records, labels)
    if res.interrupted:
        print(f"interrupted: {len(records)} of {len(items)} runs finished (statistics above)", file=sys.stderr)
        return 130
    if args.output:
        key = args.pick or "p90"
        best = pick(stats, key)
        if best is None:
            print("error: no plan without a failed run to pick; nothing written", file=sys.stderr)
            return int(ExitCode.NO_PLAN)
        save_plan(plans[best], output_path(args.output, args.force), overwrite=args.force)
        print(f"picked {labels[best]} ({key} {stats[best].value(key) / 60.0:.1f} min): {args.output}")
    failed = sum(len(s.failed) for s in stats)
    if failed:
        print(f"{failed} run(s) failed (named above)", file=sys.stderr)
        return int(ExitCode.VIOLATIONS)
    return int(ExitCode.OK)


def write_report(path: str, instance: str, files: list[str], stats: list[PlanStats], records: list[dict],
                 options: RunOptions, res, runs: int, seed: int) -> None:
    """The statistics as JSON (with every run's record) or CSV (one row per plan, times in s)."""
    if Path(path).suffix.lower() == ".csv":
        rigs = sorted({r for s in stats for r in s.idle_share})
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["plan", "file", "nominal_ttc_s", "runs", "ok", "failed", "mean_s", "p50_s", "p90_s",
                        "p99_s", "replan_share", "most_critical"] + [f"idle_{r}" for r in rigs])
            for s, f in zip(stats, files):
                w.writerow([s.label, f, s.nominal_ttc_s, s.runs, s.ok, len(s.failed), s.mean_s, s.p50_s, s.p90_s,
                            s.p99_s, s.replan_share, s.most_critical] + [s.idle_share.get(r) for r in rigs])
        return
    doc = {"format": REPORT_FORMAT, "instance": instance, "runs_per_plan": runs, "seed": seed,
           "options": options.to_json(), "where": res.where, "wall_s": res.wall_s, "interrupted": res.interrupted,
           "plans": [dict(s.to_json(), file=f) for s, f in zip(stats, files)], "records": records}
    Path(path).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


def plot_file(path: str, instance: str, stats: list[PlanStats], records: list[dict], labels: list[str]) -> None:
    """Histogram (left) and CDF (right) of each plan's verified executed TTCs."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plotting.robust import plot_robust
    samples = {labels[p]: [r["ttc_s"] for r in records if r["plan"] == p and r["ok"]] for p in range(len(labels))}
    nominal = {s.label: s.nominal_ttc_s for s in stats}
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5))
    plot_robust(samples, nominal, kind="hist", ax=a, title=f"{instance}: executed TTC")
    plot_robust(samples, nominal, kind="cdf", ax=b, title="CDF (dot: P90)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
