"""Plan realisation: turn per-rig visit sequences and a schedule into a :class:`~dp3_cp.plan.Plan`.

Solver-neutral: the CP-SAT planner and the heuristic search both describe their
answer as, per rig, the holes it drills in order, each with its grid heading
and its times (:class:`Visit`), and the start of its park leg
(:class:`RigSchedule`). :func:`realise` turns that into legs:

- every motion is an oracle transition; the one the solver chose is kept when
  it touches none of the piles that exist when it is driven (holes whose drill
  leg ends before the motion arrives, except the hole it leaves), otherwise the
  oracle re-plans it around exactly those piles (recorded in
  :attr:`Realised.replanned`);
- times are earliest times: a leg never starts before the time asked, and later
  when the rig is not ready (a re-planned motion that takes longer pushes the
  rest of that rig's legs back; :attr:`Realised.shift_s` says by how much);
- a rig waits by standing still between legs (on the hole it leaves, or at the
  hole it reached before levelling), which the plan format allows; a wait inside
  a move (``hold_s`` of a visit) is written as a repeated pose at the move's start.

Units: seconds; headings are grid indices here (radians in the plan's paths).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from .instance import Instance
from .motion.api import Endpoint, MotionOracle, Transition
from .plan import Activity, Move, Plan, RigPlan, T


@dataclass(frozen=True)
class Visit:
    """A hole a rig drills: target id, grid heading index, and when things happen (s).

    ``move_start_s``: earliest start of the motion towards the hole; ``level_start_s``:
    earliest start of levelling; ``drill_start_s``, ``drill_end_s``, ``delevel_end_s``: optional
    explicit times (default: one after another at nominal durations). ``transition``: the motion
    the solver chose (None: ask the oracle). ``hold_s``: wait at the origin inside the move.
    """

    target: str
    heading: int
    move_start_s: float
    level_start_s: float
    drill_start_s: float | None = None
    drill_end_s: float | None = None
    delevel_end_s: float | None = None
    transition: Transition | None = None
    hold_s: float = 0.0


@dataclass(frozen=True)
class RigSchedule:
    """One rig's visits in order and the earliest start (s) of its park leg (and its chosen motion)."""

    rig_id: str
    visits: tuple[Visit, ...]
    park_start_s: float
    park_transition: Transition | None = None


@dataclass
class Realised:
    """The plan, the transition driven for each move (per rig, in order), the re-plans made and
    the largest delay (s) any rig got against the times asked for."""

    plan: Plan
    transitions: dict[str, list[Transition]]
    replanned: list[tuple[str, Endpoint, Endpoint, frozenset[str], Transition | None]] = field(default_factory=list)
    shift_s: float = 0.0
    failures: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether every motion was found."""
        return not self.failures


def _same_pose(a, b) -> bool:
    dh = abs((a.heading - b.heading + math.pi) % (2 * math.pi) - math.pi)
    return math.hypot(a.x - b.x, a.y - b.y) <= 0.01 and math.degrees(dh) <= 0.5


def planned_drill_ends(instance: Instance, schedules: Sequence[RigSchedule]) -> dict[str, float]:
    """Drill end (s) of every visit, as asked for (explicit or nominal)."""
    out: dict[str, float] = {}
    for s in schedules:
        model = instance.model_of(s.rig_id)
        for v in s.visits:
            if v.drill_end_s is not None:
                out[v.target] = v.drill_end_s
            else:
                ds = v.drill_start_s if v.drill_start_s is not None else v.level_start_s + model.level_s
                out[v.target] = ds + instance.drill_time(v.target, model)
    return out


def _move(origin: str, dest: str, tr: Transition, t0: float, hold: float) -> Move:
    p = np.array(tr.path, dtype=float, copy=True)
    p[:, T] += t0 + hold
    if hold > 0:
        first = p[0].copy()
        first[T] = t0
        p = np.vstack([first, p])
    return Move(origin, dest, p)


def realise(instance: Instance, oracle: MotionOracle, schedules: Sequence[RigSchedule], *,
            solver: Mapping | None = None) -> Realised:
    """Build the plan of ``schedules`` (one per rig of the instance; rigs missing drill nothing)."""
    by_rig = {s.rig_id: s for s in schedules}
    drill_end = planned_drill_ends(instance, schedules)
    rigs: list[RigPlan] = []
    used: dict[str, list[Transition]] = {}
    replanned: list = []
    failures: list[str] = []
    worst = 0.0

    def drive(rid: str, o: Endpoint, d: Endpoint, chosen: Transition | None, t0: float) -> Transition | None:
        est = chosen.duration_s if chosen is not None else 0.0
        piles = frozenset(k for k, te in drill_end.items()
                          if te < t0 + est + 1e-9 and not (o.is_hole and o.ref == k)
                          and not (d.is_hole and d.ref == k))
        if chosen is not None and not (frozenset(chosen.touches) & piles):
            return chosen
        tr = oracle.transition(rid, o, d, piles)
        replanned.append((rid, o, d, piles, tr))
        if tr is None:
            failures.append(f"rig {rid}: no motion from {_label(o)} to {_label(d)} around piles "
                            f"{', '.join(sorted(piles)) or '(none)'}")
        return tr

    for rig in instance.rigs:
        rid = rig.id
        model = instance.models[rig.model]
        sched = by_rig.get(rid, RigSchedule(rid, (), 0.0))
        legs: list = []
        used[rid] = []
        clock = 0.0  # when the rig is free
        here = Endpoint.start(rid)
        here_id = "start"
        for v in sched.visits:
            dest = Endpoint.hole(v.target, v.heading)
            t_move = max(v.move_start_s, clock)
            tr = drive(rid, here, dest, v.transition, t_move + v.hold_s)
            if tr is None:
                break
            used[rid].append(tr)
            mv = _move(here_id, v.target, tr, t_move, v.hold_s)
            legs.append(mv)
            arrive = mv.t_end
            lvl = max(v.level_start_s, arrive)
            ds = max(v.drill_start_s if v.drill_start_s is not None else lvl + model.level_s, lvl + model.level_s)
            de = max(v.drill_end_s if v.drill_end_s is not None else ds + instance.drill_time(v.target, model),
                     ds + instance.drill_time(v.target, model))
            dl = max(v.delevel_end_s if v.delevel_end_s is not None else de + model.delevel_s, de + model.delevel_s)
            worst = max(worst, lvl - v.level_start_s)
            legs += [Activity("level", v.target, lvl, ds), Activity("drill", v.target, ds, de),
                     Activity("delevel", v.target, de, dl)]
            clock = dl
            here, here_id = dest, v.target
        else:
            park = Endpoint.park(rid)
            if not sched.visits and _same_pose(rig.start, rig.park):
                pass
            else:
                t_move = max(sched.park_start_s, clock)
                worst = max(worst, t_move - sched.park_start_s)
                tr = drive(rid, here, park, sched.park_transition, t_move)
                if tr is not None:
                    used[rid].append(tr)
                    legs.append(_move(here_id, "park", tr, t_move, 0.0))
        rigs.append(RigPlan(rid, tuple(legs)))
    ttc = max((r.legs[-1].t_end for r in rigs if r.legs), default=0.0)
    plan = Plan(instance.name, float(ttc), tuple(rigs), dict(solver or {}))
    return Realised(plan, used, replanned, worst, failures)


def _label(p: Endpoint) -> str:
    return f"{p.ref} (heading {p.heading})" if p.is_hole else f"{p.kind} of {p.ref}"
