"""``dp3 bench verify``: time ``verify()`` on a synthetic plan of a given size.

The plan is built in code, not solved: ``--rigs`` rows of holes ``--spacing``
m apart, each rig backing from hole to hole with a detour (reverse past the
next hole, stop for the gear change, forward onto it), so that every move has
a cusp and rigs work side by side ``--row-gap`` m apart. Prints the size of the plan and
the best of ``--repeat`` wall times of verify().
"""
from __future__ import annotations

import argparse
import math
import time

from ..instance import Instance, Pose, Rig, Target, load_rig_model, models_search_path
from ..plan import PARK, START, Move, Plan, RigPlan
from ..verify import verify
from ..verify.sampling import continue_from, hold, nominal_dwell, straight_path


def synthetic(holes: int, rigs: int, spacing: float, model_name: str, detour: float, row_gap: float = 10.0,
              margin: float = 3.5) -> tuple[Instance, Plan]:
    """A bench of ``rigs`` rows ``row_gap`` m apart (``holes`` in all) and a valid hand-built plan on it.

    The geofence runs ``margin`` m beside the outer rows, so that most footprints
    get the exact polygon test, and neighbouring rigs get the exact overlap test.
    """
    path = next(d / f"{model_name}.json" for d in models_search_path() if (d / f"{model_name}.json").is_file())
    m = load_rig_model(path)
    per = [holes // rigs + (1 if k < holes % rigs else 0) for k in range(rigs)]
    targets, rig_list, plans = [], [], []
    n = 0
    for k in range(rigs):
        y = row_gap * k
        xs = [spacing * (per[k] - 1 - j) for j in range(per[k])]
        ids = [f"T{n + j + 1:03d}" for j in range(per[k])]
        n += per[k]
        targets += [Target(i, x, y, 15.0) for i, x in zip(ids, xs)]
        start, park = Pose(xs[0] + 20.0, y, 0.0), Pose(xs[-1] - 4.0, y, 0.0)
        rig_list.append(Rig(f"R{k + 1}", m.name, start, park))
        legs: list = []
        x, t, here = start.x, 0.0, START
        for tid, tx in zip(ids, xs):
            if here == START:
                p = straight_path(x, y, 0.0, tx - x, t, m)
            else:  # back past the hole, stop, drive forward onto it
                p = straight_path(x, y, 0.0, tx - x - detour, t, m)
                p = continue_from(hold(p, m.gear_change_s), detour, m)
            legs.append(Move(here, tid, p))
            t = p[-1, 0]
            legs += nominal_dwell(tid, t, m, m.drill_time(15.0))
            t, x, here = legs[-1].t_end, tx, tid
        p = continue_from(hold(straight_path(x, y, 0.0, park.x - 4.0 - x, t, m), m.gear_change_s), 4.0, m)
        legs.append(Move(here, PARK, p))
        plans.append(RigPlan(f"R{k + 1}", tuple(legs)))
    xmax = max(t.x for t in targets) + 40.0
    xmin = min(t.x for t in targets) - detour - 30.0
    ytop = row_gap * (rigs - 1) + m.width / 2 + margin
    ybot = -m.width / 2 - margin
    fence = ((xmin, ybot), (xmax, ybot), (xmax, ytop), (xmin, ytop))
    inst = Instance(f"synthetic{holes}", fence, tuple(targets), tuple(rig_list), {m.name: m})
    ttc = max(r.t_end for r in plans)
    return inst, Plan(inst.name, ttc, tuple(plans), {"name": "synthetic"})


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("verify", help="time verify() on a synthetic plan")
    p.add_argument("--holes", type=int, default=76)
    p.add_argument("--rigs", type=int, default=3)
    p.add_argument("--spacing", type=float, default=16.0, help="m between holes of a row")
    p.add_argument("--detour", type=float, default=8.0, help="m reversed past each next hole")
    p.add_argument("--row-gap", type=float, default=10.0, help="m between rows (one row per rig)")
    p.add_argument("--margin", type=float, default=3.5, help="m from the outer footprints to the geofence")
    p.add_argument("--model", default="pitviper-311")
    p.add_argument("--repeat", type=int, default=3)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    inst, plan = synthetic(args.holes, args.rigs, args.spacing, args.model, args.detour, args.row_gap, args.margin)
    samples = sum(len(mv.path) for r in plan.rigs for mv in r.moves())
    best = math.inf
    for _ in range(max(1, args.repeat)):
        t0 = time.perf_counter()
        violations = verify(inst, plan)
        best = min(best, time.perf_counter() - t0)
    print(f"{inst.name}: {len(inst.targets)} holes, {len(inst.rigs)} rigs, {samples} path samples, "
          f"TTC {plan.ttc_s:.0f} s: {len(violations)} violations; verify best of {args.repeat}: {best:.3f} s")
    for v in violations[:10]:
        print(f"  {v}")
    return 0 if not violations else 1
