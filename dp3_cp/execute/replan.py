"""Re-planning after a breakdown: the orphaned holes go to the rigs still on the bench.

The CP-SAT planner (:func:`dp3_cp.cp.solve_cp`) plans whole benches from start
poses; it has no entry point for a fleet caught mid-execution. So the
remaining work is posed as a *sub-instance* it can solve:

* targets: the holes of the broken rig whose drilling did not finish
  (including one it was drilling when it broke down);
* rigs: the rigs still on the bench that have not yet started their last move
  (to park), each starting and ending on its own park pose;
* obstacles: the instance's obstacles plus the pile of every other hole (all of
  them exist by the time the new work starts), as polygons circumscribing the
  pile discs.

Re-balancing (when the TTC estimate grows past a threshold) first takes from
the critical rig (the one whose park arrival is latest) the holes it has not
started moving to, sends it to park from its last started hole (a path from
the motion oracle, :func:`oracle_park_path`), and re-plans those holes as above
for every rig that can take work, itself included; the result is kept only if
the STN's TTC estimate improves.

The sub-plan is spliced in after each rig's own work: its move to park runs on
into the first new hole (a stand-still on the park pose, long enough for a gear
change, joins the two paths), and the new legs follow, all shifted to start
after the last planned leg of the current plan, so that in the spliced plan's
order every new interval comes after every old one. The executive then runs
the new intervals as soon as their STN predecessors allow, not at those
shifted times.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Callable

import numpy as np

from ..geometry import circles
from ..instance import Instance, Rig, Rules
from ..plan import G, PARK, START, T, Activity, Move, Plan, RigPlan

#: a function planning a sub-instance: instance -> plan (or None when it finds none)
Planner = Callable[[Instance], "Plan | None"]
#: a motion from a hole to a rig's park pose: (rig id, hole id, heading on the hole (rad), piles to avoid)
#: -> path (N, 5) with times from 0 s, or None
ParkPath = Callable[[str, str, float, frozenset], "np.ndarray | None"]


def pile_polygons(instance: Instance, holes: list[str], radius: float, quad_segs: int = 8) -> list:
    """Polygons circumscribing the pile discs (``radius`` m) of ``holes``."""
    if not holes:
        return []
    r_out = radius / math.cos(math.pi / (4 * quad_segs))
    xs = [instance.target(h).x for h in holes]
    ys = [instance.target(h).y for h in holes]
    return list(circles(np.array(xs), np.array(ys), r_out, quad_segs=quad_segs))


def sub_instance(instance: Instance, orphans: list[str], rigs: list[str]) -> Instance:
    """The bench of the remaining work: ``orphans`` for ``rigs`` (start = park = their park pose)."""
    others = [t.id for t in instance.targets if t.id not in set(orphans)]
    radius = max(instance.models[instance.rig(r).model].pile_radius for r in rigs)
    piles = pile_polygons(instance, others, radius)
    obstacles = tuple(instance.obstacles) + tuple(tuple(map(tuple, np.asarray(p.exterior.coords)[:-1]))
                                                  for p in piles)
    new_rigs = tuple(Rig(r, instance.rig(r).model, instance.rig(r).park, instance.rig(r).park) for r in rigs)
    keep = set(orphans)
    rules = Rules(tuple(h for h in instance.rules.drill_last if h in keep),
                  {r: frozenset(h for h in instance.rules.forbid.get(r, ()) if h in keep) for r in rigs
                   if r in instance.rules.forbid},
                  {h: v for h, v in instance.rules.headings.items() if h in keep})
    return replace(instance, name=f"{instance.name}-replan", targets=tuple(instance.target(h) for h in orphans),
                   rigs=new_rigs, obstacles=obstacles, rules=rules, source="")


def _shift(leg, dt: float):
    if isinstance(leg, Move):
        p = leg.path.copy()
        p[:, T] += dt
        return Move(leg.origin, leg.dest, p)
    return Activity(leg.kind, leg.target, leg.t_start + dt, leg.t_end + dt)


def splice(instance: Instance, plan: Plan, sub: Plan, after_s: float) -> Plan:
    """``plan`` with the legs of ``sub`` appended after each rig's move to park, from ``after_s`` (s) on."""
    gear_s = max(instance.model_of(r.id).gear_change_s for r in plan.rigs)
    shift = after_s + gear_s
    new_rigs = []
    for rp in plan.rigs:
        try:
            extra = sub.rig(rp.id).legs
        except KeyError:
            extra = ()
        if not extra or not rp.legs:
            new_rigs.append(rp)
            continue
        last = rp.legs[-1]
        first = extra[0]
        assert isinstance(last, Move) and last.dest == PARK and isinstance(first, Move) and first.origin == START
        tail = first.path.copy()
        tail[:, T] += shift
        end = last.path[-1].copy()
        end[G] = tail[0, G]
        hold = end.copy()
        hold[T] = max(after_s, end[T])
        merged = np.vstack([last.path[:-1], end, hold, tail])
        legs = list(rp.legs[:-1]) + [Move(last.origin, first.dest, merged)] + [_shift(leg, shift) for leg in extra[1:]]
        new_rigs.append(RigPlan(rp.id, tuple(legs), rp.removed_at_s))
    ttc = max((r.t_end for r in new_rigs if r.removed_at_s is None), default=0.0)
    solver = dict(plan.solver)
    solver["replanned"] = list(solver.get("replanned", [])) + [dict(sub.solver)]
    return Plan(plan.instance, ttc, tuple(new_rigs), solver, plan.executed)


def truncate(instance: Instance, plan: Plan, rig: str, last_hole: str, path: np.ndarray) -> Plan:
    """``plan`` with ``rig`` going to park straight after ``last_hole`` along ``path`` (times from 0 s)."""
    rp = plan.rig(rig)
    cut = next(i for i, leg in enumerate(rp.legs)
               if isinstance(leg, Activity) and leg.kind == "delevel" and leg.target == last_hole)
    p = np.array(path, float)
    p[:, T] += rp.legs[cut].t_end - p[0, T]
    legs = tuple(rp.legs[:cut + 1]) + (Move(last_hole, PARK, p),)
    rigs = tuple(RigPlan(r.id, legs, r.removed_at_s) if r.id == rig else r for r in plan.rigs)
    return Plan(plan.instance, max((r.t_end for r in rigs if r.removed_at_s is None), default=0.0), rigs,
                plan.solver, plan.executed)


def oracle_park_path(instance: Instance) -> ParkPath:
    """A :data:`ParkPath` asking the motion oracle (built on first use)."""
    holder: list = []

    def park_path(rig: str, hole: str, heading: float, piles: frozenset) -> np.ndarray | None:
        from ..motion.api import Endpoint
        from ..motion.oracle import Oracle
        if not holder:
            holder.append(Oracle(instance))
        k = instance.settings.grid_index(math.degrees(heading))
        if k is None:
            return None
        tr = holder[0].transition(rig, Endpoint.hole(hole, k), Endpoint.park(rig), frozenset(piles))
        return None if tr is None else tr.path
    return park_path


def search_planner(time_limit: float = 20.0, seed: int = 0) -> Planner:
    """A :data:`Planner` running the paper's heuristic search, :func:`dp3_cp.search.solve.solve_search`."""
    def plan_it(inst: Instance) -> Plan | None:
        from ..search.solve import solve_search
        return solve_search(inst, time_limit=time_limit, seed=seed).plan
    return plan_it


def cp_planner(time_limit: float = 20.0, seed: int = 0) -> Planner:
    """A :data:`Planner` running :func:`dp3_cp.cp.solve_cp` (imported on first use)."""
    def plan_it(inst: Instance) -> Plan | None:
        from ..cp.solve import solve_cp
        res = solve_cp(inst, time_limit=time_limit, workers=1, seed=seed)
        return res.plan
    return plan_it
