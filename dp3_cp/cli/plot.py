"""``dp3 plot INSTANCE [PLAN] -o FILE.png``: draw a bench, or a plan over its bench.

Uses matplotlib's Agg backend (no display needed); never replaces the output
without ``--force``; invalid files exit 2 with the key named.
"""
from __future__ import annotations

import argparse

from ..instance import load_instance
from ..plan import load_plan_for
from .common import add_force, output_path, help_text


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="draw a bench, or a plan over its bench, to an image file",
                       description=help_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("instance", help="instance file (dp3-instance/1)")
    p.add_argument("plan", nargs="?", help="plan file (dp3-plan/1)")
    p.add_argument("-o", "--output", required=True, help="image file to write (.png, .svg, .pdf)")
    p.add_argument("--dpi", type=int, default=150, help="resolution of raster images (default 150)")
    p.add_argument("--no-ids", action="store_true", help="leave out the hole ids")
    p.add_argument("--footprints", action="store_true", help="with a plan: outline the rig at every hole it drills")
    p.add_argument("--order", action=argparse.BooleanOptionalAction, default=None,
                   help="with a plan: number each rig's holes in drilling order (default: on up to 120 holes)")
    add_force(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = output_path(args.output, args.force)
    inst = load_instance(args.instance)
    plan = load_plan_for(inst, args.plan) if args.plan else None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plotting.bench import plot_instance, plot_plan

    hole_ids = False if args.no_ids else None
    if plan is not None:
        ax = plot_plan(inst, plan, hole_ids=hole_ids, footprints=args.footprints, order=args.order)
    else:
        ax = plot_instance(inst, hole_ids=hole_ids)
    fig = ax.figure
    fig.tight_layout()
    fig.savefig(out, dpi=args.dpi, bbox_inches="tight")
    plt.close(fig)
    print(f"{out}: {'plan' if plan is not None else 'bench'} {inst.name}")
    return 0
