"""Reading a CP-SAT solution back: per-rig routes with headings, options and times,
the hint for the next lazy iteration, and the realisation input (:mod:`dp3_cp.realise`)."""
from __future__ import annotations

from dataclasses import dataclass

from ortools.sat.python import cp_model

from ..realise import RigSchedule, Visit
from . import scaling
from .arcs import Option
from .model import PARK, START, Item, PlanModel


@dataclass(frozen=True)
class Stop:
    """One hole of a route: target, heading, the option driven into it, and its times (units)."""

    target: str
    heading: int
    scope: str
    option: Option
    mstart: int
    arr: int
    lvl: int
    ds: int
    de: int
    dep: int
    leave: int


@dataclass(frozen=True)
class Route:
    """One rig's route: its stops, its park leg (scope, option or None), and rig times (units)."""

    rig: str
    stops: tuple[Stop, ...]
    park_scope: str
    park_option: Option | None
    lstart: int
    pstart: int
    park: int


@dataclass
class Solution:
    """Routes of every rig, the TTC (units), objective, bound and the raw values (by variable name)."""

    routes: dict[str, Route]
    ttc_u: int
    objective: float
    values: dict[str, int]


def read_solution(pm: PlanModel, solver: cp_model.CpSolver) -> Solution:
    """Follow each rig's arcs from its start; collect the times and chosen options."""
    val = solver.value
    heading = {}
    for (j, b), v in pm.h.items():
        if solver.boolean_value(v):
            heading[j] = b
    chosen: dict[str, tuple[str, Option]] = {}  # dest key -> option
    for key, v in pm.o.items():
        if solver.boolean_value(v):
            opt = pm.option[key]
            dest = opt.dest.ref if opt.dest.is_hole else f"park:{opt.dest.ref}"
            chosen[dest] = (key[0], opt)
    succ: dict[tuple[str, str], str] = {}
    for (r, a, b), v in pm.x.items():
        if solver.boolean_value(v):
            succ[(r, a)] = b
    routes = {}
    for rig in pm.instance.rigs:
        r = rig.id
        stops = []
        here = START
        while True:
            nxt = succ.get((r, here))
            if nxt is None or nxt == PARK:
                break
            scope, opt = chosen[nxt]
            tj = {k: val(var) for k, var in pm.t[nxt].items()}
            stops.append(Stop(nxt, heading[nxt], scope, opt, tj["mstart"], tj["arr"], tj["lvl"], tj["ds"],
                              tj["de"], tj["dep"], tj["leave"]))
            here = nxt
        ps, po = chosen.get(f"park:{r}", (r, None))
        if not stops:
            po = None
        rr = {k: val(var) for k, var in pm.r[r].items()}
        routes[r] = Route(r, tuple(stops), ps, po, rr["lstart"], rr["pstart"], rr["park"])
    values = {}
    for group in (pm.x, pm.skip, pm.h, pm.o):
        for v in group.values():
            values[v.name] = int(solver.boolean_value(v))
    for d in (*pm.t.values(), *pm.r.values()):
        for v in d.values():
            values[v.name] = int(val(v))
    values[pm.ttc.name] = int(val(pm.ttc))
    return Solution(routes, int(val(pm.ttc)), float(solver.objective_value), values)


def add_hint(pm: PlanModel, values: dict[str, int]) -> int:
    """Hint every variable of ``pm`` whose name has a value in ``values``; returns how many."""
    n = 0
    for group in (pm.x, pm.skip, pm.h, pm.o):
        for v in group.values():
            if v.name in values:
                pm.model.add_hint(v, values[v.name])
                n += 1
    for d in (*pm.t.values(), *pm.r.values()):
        for v in d.values():
            if v.name in values:
                pm.model.add_hint(v, values[v.name])
                n += 1
    return n


def schedules(pm: PlanModel, sol: Solution) -> list[RigSchedule]:
    """The realisation input of a solution: model times in seconds, activities at their rounded-up
    durations (never shorter than nominal), the chosen transitions."""
    out = []
    for r, route in sol.routes.items():
        visits = tuple(
            Visit(s.target, s.heading, scaling.seconds(s.mstart), scaling.seconds(s.lvl),
                  drill_start_s=scaling.seconds(s.ds), drill_end_s=scaling.seconds(s.de),
                  delevel_end_s=scaling.seconds(s.dep), transition=s.option.transition)
            for s in route.stops)
        park_tr = route.park_option.transition if route.park_option is not None else None
        if not route.stops and pm.arcs.direct[r] is not None and not pm.stays[r]:
            park_tr = pm.arcs.direct[r].transition
        out.append(RigSchedule(r, visits, scaling.seconds(route.pstart), park_tr))
    return out


def items_of(pm: PlanModel, route: Route) -> list[tuple[Item, float, float, Option | None]]:
    """The occupancy items of one route with their model time windows (s) and their option
    (for motions): start stand, then per stop its motion and its stand, the park leg and stand."""
    r = route.rig
    sec = scaling.seconds
    out: list[tuple[Item, float, float, Option | None]] = [(Item("start", r), 0.0, sec(route.lstart), None)]
    for s in route.stops:
        out.append((Item("move", s.scope, s.option.name), sec(s.mstart), sec(s.arr), s.option))
        out.append((Item("dwell", s.target, s.heading), sec(s.arr), sec(s.leave), None))
    if route.stops and route.park_option is not None:
        out.append((Item("move", route.park_scope, route.park_option.name), sec(route.pstart), sec(route.park),
                    route.park_option))
    elif not route.stops and pm.arcs.direct[r] is not None and not pm.stays[r]:
        out.append((Item("direct", r), sec(route.pstart), sec(route.park), pm.arcs.direct[r]))
    out.append((Item("park", r), sec(route.park), sec(pm.horizon + 1), None))
    return out
