"""``dp3 simulate INSTANCE PLAN -o EXECUTED.json``: run a plan in the 1 Hz simulator.

Prints the planned TTC (the earliest-time solution of the plan's STN) and the
final TTC of the run, then checks the executed plan with the verifier (exit 1
when it breaks a rule). Contingencies: ``--delay RIG:HOLE:KIND:SECONDS``
(KIND move, level, drill or delevel), ``--stop RIG:T:SECONDS``,
``--breakdown RIG:T``; malformed ones exit with code 2. While it runs, stderr
shows the simulated time against the TTC estimate (redrawn in place on a
terminal; elsewhere a line every few seconds; -q for none).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import ExitCode, InputError, Problem
from ..execute.contingency import parse_all
from ..execute.records import write_ttc_csv
from ..execute.run import RunSettings, simulate
from ..instance import load_instance
from ..plan import load_plan_for, save_plan
from ..progress import RunStatus
from ..verify import verify
from .common import add_force, output_path, help_text


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="execute a plan in the 1 Hz simulator (delays, stops, breakdowns)",
                       description=help_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("instance", help="dp3-instance/1 file")
    p.add_argument("plan", help="dp3-plan/1 file to execute")
    p.add_argument("-o", "--output", required=True, help="executed plan to write (dp3-plan/1, executed: true)")
    p.add_argument("--seed", type=int, default=0, help="seed of the duration model (default 0)")
    p.add_argument("--noise", type=float, default=0.0,
                   help="scale of rock hardness, drilling, levelling and tramming noise (default 0: nominal)")
    p.add_argument("--delay", action="append", default=[], metavar="RIG:HOLE:KIND:SECONDS",
                   help="delay one activity (KIND move|level|drill|delevel); repeatable")
    p.add_argument("--stop", action="append", default=[], metavar="RIG:T:SECONDS",
                   help="unplanned stop of a rig at time T for SECONDS; repeatable")
    p.add_argument("--breakdown", action="append", default=[], metavar="RIG:T",
                   help="the rig leaves the bench at time T; its holes are re-planned; repeatable")
    p.add_argument("--no-replan", action="store_true", help="do not re-plan the holes of a broken-down rig")
    p.add_argument("--replan-time-limit", type=float, default=20.0,
                   help="time limit (s) of each re-planning, after the motion tables of the remaining work "
                        "are built; the current plan's order and headings are the warm start (default 20)")
    p.add_argument("--replan-solver", choices=("cp", "search"), default="cp",
                   help="planner of the re-planned work: CP-SAT (default) or the paper's heuristic search")
    p.add_argument("--replan-append", action="store_true",
                   help="after a breakdown, re-plan the orphaned holes after the other rigs' own work only "
                        "(default: jointly with their remaining work, from where they are; this is its fallback)")
    p.add_argument("--replan-threshold", type=float, default=None, metavar="F",
                   help="re-balance the remaining work (CP-SAT) when the TTC estimate exceeds the planned TTC "
                        "by the fraction F (e.g. 0.1); kept only if the estimate improves")
    p.add_argument("--log", metavar="EVENTS.jsonl", help="write the event log (JSON lines, flushed every tick)")
    p.add_argument("--resume", metavar="EVENTS.jsonl", help="resume the run recorded in this event log "
                                                            "(same options as the run that wrote it)")
    p.add_argument("--ttc", metavar="TTC.csv", help="write the TTC estimate of every tick (CSV)")
    p.add_argument("--gantt", metavar="FILE.png", help="draw the Gantt chart, planned against executed")
    p.add_argument("--plot-ttc", metavar="FILE.png", help="draw the TTC estimate over time")
    p.add_argument("--animate", metavar="FILE.gif", help="write an animation of the run (GIF)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line while the run goes")
    add_force(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    instance = load_instance(args.instance)
    plan = load_plan_for(instance, args.plan)
    if args.noise < 0:
        raise InputError(Problem("--noise", "", f"expected a non-negative number, got {args.noise:g}"))
    contingencies = parse_all(args.delay, args.stop, args.breakdown, instance)
    out = output_path(args.output, args.force)
    if args.resume and args.log and Path(args.log).resolve() != Path(args.resume).resolve():
        raise InputError(Problem("--log", args.log, "with --resume the run appends to the resumed log; "
                                                    "leave out --log"))
    if args.log and not args.resume:
        output_path(args.log, args.force)
    for extra in (args.ttc, args.gantt, args.plot_ttc, args.animate):
        if extra:
            output_path(extra, args.force)
    problems = verify(instance, plan)
    if problems:
        print(f"warning: {args.plan}: the plan breaks {len(problems)} rule(s); first: {problems[0]}",
              file=sys.stderr)
    if args.replan_threshold is not None and not args.replan_threshold > 0:
        raise InputError(Problem("--replan-threshold", "", f"expected a positive fraction, got "
                                                           f"{args.replan_threshold:g}"))
    settings = RunSettings(args.seed, args.noise, tuple(contingencies), not args.no_replan, args.replan_time_limit,
                           args.replan_threshold, args.replan_solver,
                           "append" if args.replan_append else "joint")
    status = None if args.quiet else RunStatus(planned_ttc_s=plan.ttc_s)
    try:
        res = simulate(instance, plan, settings, log_path=args.log, resume=args.resume, progress=status)
    finally:
        if status is not None:
            status.close()
    save_plan(res.executed, out, overwrite=args.force)
    if args.ttc:
        write_ttc_csv(res.history, args.ttc)
    print(f"planned TTC {plan.ttc_s:.1f} s (plan file); {res.planned_ttc:.1f} s (earliest times of its STN)")
    print(f"final TTC   {res.final_ttc:.1f} s ({res.final_ttc - res.planned_ttc:+.1f} s)")
    print(f"ticks       {res.ticks} in {res.wall_s:.2f} s")
    for t, what in res.contingency_log:
        print(f"  t={t:.0f} s: {what}")
    for note in res.notes:
        print(f"  {note}")
    _pictures(args, instance, plan, res)
    violations = verify(instance, res.executed)
    if violations:
        print(f"executed plan breaks {len(violations)} rule(s):", file=sys.stderr)
        for v in violations[:20]:
            print(f"  {v}", file=sys.stderr)
        return int(ExitCode.VIOLATIONS)
    print(f"executed plan verified: {out}")
    return int(ExitCode.OK)


def _pictures(args: argparse.Namespace, instance, plan, res) -> None:
    if not (args.gantt or args.plot_ttc or args.animate):
        return
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plotting.animate import animate_run
    from ..execute.contingency import Stop
    from ..plotting.gantt import applied_stops, plot_gantt
    from ..plotting.ttc import plot_ttc
    if args.gantt:
        stops = applied_stops(res.executed, [c for c in res.simulator.contingencies if isinstance(c, Stop)])
        ax = plot_gantt(instance, plan, res.executed, stops=stops)
        ax.figure.savefig(args.gantt, dpi=120, bbox_inches="tight")
        plt.close(ax.figure)
    if args.plot_ttc:
        ax = plot_ttc(res.history, planned_ttc=res.planned_ttc, contingencies=res.contingency_log,
                      title=f"{plan.instance}: TTC estimate")
        ax.figure.savefig(args.plot_ttc, dpi=120, bbox_inches="tight")
        plt.close(ax.figure)
    if args.animate:
        animate_run(instance, res.executed, args.animate, step_s=max(30.0, res.final_ttc / 200.0))
        plt.close("all")
