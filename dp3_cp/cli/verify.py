"""``dp3 verify INSTANCE PLAN``: check a plan against every rule of docs/RULES.md.

Exit 0 with ``valid: N holes, M rigs, TTC ... s``; exit 1 with one line per
violation; exit 2 when a file is invalid (raised as InputError, reported by
cli/main.py).
"""
from __future__ import annotations

import argparse

from ..errors import ExitCode
from ..instance import load_instance
from ..plan import load_plan_for
from ..verify import verify


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("verify", help="check a plan against every rule (exit 0 valid, 1 violations)")
    parser.add_argument("instance", help="dp3-instance/1 file")
    parser.add_argument("plan", help="dp3-plan/1 file")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    instance = load_instance(args.instance)
    plan = load_plan_for(instance, args.plan)
    violations = verify(instance, plan)
    if violations:
        for v in violations:
            print(v)
        n = len(violations) + sum(v.repeats for v in violations)
        print(f"invalid: {n} violation{'s' if n != 1 else ''} ({len(violations)} listed)")
        return int(ExitCode.VIOLATIONS)
    kind = "executed plan" if plan.executed else "plan"
    print(f"valid: {len(instance.targets)} holes, {len(instance.rigs)} rigs, TTC {plan.ttc_s:.1f} s ({kind})")
    return int(ExitCode.OK)
