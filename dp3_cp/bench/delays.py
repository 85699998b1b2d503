"""``dp3 bench delays INSTANCE PLAN``: the paper's three delay experiments (section 7) on a plan.

Runs :func:`dp3_cp.execute.experiments.delay_experiments` (no noise, no
re-planning): the undelayed run, then one drilling delay of ``--delay`` s per
run (rig 1 in its first row where the delay reaches the other rigs, rig 1 in
its second row, the first hole of each other rig). Prints a markdown table:
the TTC and its increase, each rig's park-arrival increase (measured in the
simulator) and the TTC increase the plan's STN predicts before running, and
whether the executed plan passed the verifier with every hole drilled; then which
rigs' park arrivals moved and by how much (the paper's point: a first-row delay
of rig 1 reaches the other rigs, a second-row one does not), and whether the
run keeps the bound of :mod:`dp3_cp.execute.experiments` (a delay ``d`` moves
the TTC by at most ``d`` with the plan's orders kept). Exit status 1 when a run
fails either check.
``--plot`` draws :func:`dp3_cp.plotting.ttc.plot_delay_experiments`.
"""
from __future__ import annotations

import argparse
import os
import time

from ..cli.common import help_text
from ..errors import InputError, Problem
from ..instance import load_instance
from ..plan import load_plan_for
from .tables import markdown, resolve, write_csv


def run(args: argparse.Namespace) -> int:
    from ..cli.common import output_path
    from ..execute.experiments import delay_experiments
    from ..verify import verify
    if args.delay <= 0:
        raise InputError(Problem("--delay", str(args.delay), "expected a positive number of seconds"))
    inst_file = resolve(args.instance)
    instance = load_instance(inst_file)
    plan = load_plan_for(instance, args.plan)
    outs = [output_path(p, args.force) if p else None for p in (args.plot, args.csv)]
    t0 = time.perf_counter()
    runs = delay_experiments(instance, plan, args.delay)
    wall = time.perf_counter() - t0
    rigs = [rp.id for rp in plan.rigs]
    rows = []
    every = {t.id for t in instance.targets}
    for r in runs:
        ok = not verify(instance, r.result.executed) and set(r.result.executed.drill_legs()) == every
        row = {"run": r.label, "TTC (s)": r.ttc_s, "TTC increase (s)": r.increase_s,
               "STN predicted (s)": r.predicted_s.get("ttc"), "verified": "yes" if ok else "NO"}
        row.update({f"{rid} park (s)": r.rig_increase_s.get(rid) for rid in rigs})
        moved = r.moved()
        row["rigs moved"] = ", ".join(f"{rid} {v:+.1f}" for rid, v in moved.items()) if moved else "none"
        row["<= delay"] = "yes" if r.within_delay else "NO"
        rows.append(row)
    cols = ["run", "TTC (s)", "TTC increase (s)", "STN predicted (s)"] + [f"{rid} park (s)" for rid in rigs] + \
        ["verified", "rigs moved", "<= delay"]
    print(f"{instance.name}: plan {args.plan} (TTC {plan.ttc_s:.1f} s), drilling delays of {args.delay:g} s; "
          f"{len(runs)} runs in {wall:.1f} s (host load {os.getloadavg()[0]:.1f})")
    print(markdown(rows, cols), end="")
    print("With the plan's orders kept, a delay d raises every earliest time by at most d (longest paths, one "
          "edge grew by d; checked in '<= delay'); 'rigs moved' shows whose park arrival the delay reached.")
    if outs[0] is not None:
        import matplotlib
        matplotlib.use("Agg")
        from ..plotting.ttc import plot_delay_experiments
        axes = plot_delay_experiments(runs, delay_s=args.delay,
                                      title=f"{instance.name}: drilling delays of {args.delay:g} s")
        axes[0].figure.savefig(outs[0], dpi=110, bbox_inches="tight")
        print(f"plot: {outs[0]}")
    if outs[1] is not None:
        write_csv(rows, cols, outs[1])
        print(f"table: {outs[1]}")
    return 0 if all(r["verified"] == "yes" and r["<= delay"] == "yes" for r in rows) else 1


def register(kinds: argparse._SubParsersAction) -> None:
    p = kinds.add_parser("delays", help="the paper's three drilling-delay experiments on a plan",
                         description=help_text(__doc__).split("\n\n")[0])
    p.add_argument("instance", help="dp3-instance/1 file or a bundled bench's name")
    p.add_argument("plan", help="dp3-plan/1 file of that instance")
    p.add_argument("--delay", type=float, default=600.0, help="drilling delay (s) of each run (600)")
    p.add_argument("--plot", metavar="FILE.png", help="draw the TTC histories and per-rig increases")
    p.add_argument("--csv", metavar="FILE.csv", help="write the table as CSV")
    p.add_argument("--force", action="store_true", help="replace output files that already exist")
    p.set_defaults(func=run)
