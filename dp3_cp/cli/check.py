"""``dp3 check INSTANCE``: validate a bench file, then its geometry (:mod:`dp3_cp.check`).

Exit 0 with a one-line summary when the bench is fine, 2 when the file is
invalid (every problem named by key path), 3 when the bench is infeasible on
its face, with one line per problem naming the hole or rig.
"""
from __future__ import annotations

import argparse

from ..check import check_instance, summarize
from ..errors import InfeasibleError
from ..instance import load_instance
from .common import help_text


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check", help="validate a bench file and its geometry",
                       description=help_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("instance", help="instance file (dp3-instance/1)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    inst = load_instance(args.instance)
    problems = check_instance(inst)
    if problems:
        raise InfeasibleError([f"{args.instance}: {p}" for p in problems])
    print(f"ok: {summarize(inst)}")
    return 0
