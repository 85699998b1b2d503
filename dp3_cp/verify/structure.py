"""Rules of structure and time (RULES.md 1-6, 20, 21, removed rigs).

Walks each rig's legs once as a small state machine (``move(start -> T1)``,
``level T1``, ``drill T1``, ``delevel T1``, ``move(T1 -> T2)``, ...) and
records what the path and space-time checks need: the rig's moves, the drill
legs (with cut-short drills of removed rigs marked) and the arrival heading
on every hole.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..instance import Instance, Rig, RigModel, angle_diff_deg
from ..plan import PARK, START, Activity, Move, Plan, RigPlan
from .violation import Collector

TIME_TOL = 1e-6  #: s, times compared after the 6-decimal rounding of plan files
DURATION_TOL = 1e-6  #: s, rule 5
TTC_TOL = 1e-3  #: s, rule 6
SAME_POSE_M, SAME_POSE_DEG = 0.01, 0.5  #: start equals park (rule 3)


def leg_label(leg: Move | Activity) -> str:
    """``move T001->T002`` or ``drill T001``: how a leg is named in messages."""
    if isinstance(leg, Move):
        return f"move {leg.origin}->{leg.dest}"
    return f"{leg.kind} {leg.target}"


@dataclass
class DrillRecord:
    """A drill leg: hole, rig, leg index, times (s); ``cut_short`` when a removal interrupted it."""

    target: str
    rig: str
    leg: int
    t_start: float
    t_end: float
    cut_short: bool = False


@dataclass
class RigRoute:
    """One rig of the instance with its plan: model, moves (leg index, move), removal time (s)."""

    rig: Rig
    model: RigModel
    plan: RigPlan
    moves: list[tuple[int, Move]] = field(default_factory=list)
    #: leg index of the last move when a removal cut it short (its end is not checked)
    cut_move: int | None = None

    @property
    def removed_at(self) -> float | None:
        return self.plan.removed_at_s


@dataclass
class Analysis:
    """What the structure pass learned: routes of the known rigs (instance order) and drill legs."""

    routes: list[RigRoute]
    drills: list[DrillRecord]

    def piles(self) -> list[DrillRecord]:
        """Drill legs that leave a pile: every drill leg not cut short."""
        return [d for d in self.drills if not d.cut_short]


def check_structure(instance: Instance, plan: Plan, col: Collector) -> Analysis:
    """Check rules 1-6, 20, 21 and the removed-rig rules; return the routes for the other checks."""
    if plan.instance != instance.name:
        col.add("instance", None, None, None,
                f"plan is for instance {plan.instance!r}, the instance is {instance.name!r}")
    known = {r.id for r in instance.rigs}
    seen: dict[str, int] = {}
    for rp in plan.rigs:
        seen[rp.id] = seen.get(rp.id, 0) + 1
        if rp.id not in known:
            col.add("rigs", rp.id, None, None, f"rig {rp.id!r} is not a rig of the instance")
    for rid, n in seen.items():
        if n > 1:
            col.add("rigs", rid, None, None, f"rig {rid!r} appears {n} times in the plan")
    routes: list[RigRoute] = []
    drills: list[DrillRecord] = []
    for rig in instance.rigs:
        if rig.id not in seen:
            col.add("rigs", rig.id, None, None, f"rig {rig.id!r} of the instance is missing from the plan")
            continue
        rp = plan.rig(rig.id)
        route = RigRoute(rig, instance.models[rig.model], rp)
        _check_rig(instance, route, plan.executed, col, drills)
        routes.append(route)
    _check_drills(instance, drills, col)
    _check_ttc(plan, routes, col)
    return Analysis(routes, drills)


def _check_rig(instance: Instance, route: RigRoute, executed: bool, col: Collector,
               drills: list[DrillRecord]) -> None:
    rid, model, legs = route.rig.id, route.model, route.plan.legs
    removed = route.removed_at
    targets = {t.id for t in instance.targets}
    pos = START  # where the rig is: "start", a target id, or "park"
    expect: tuple[str, str] = ("move", START)  # (kind, origin or target)
    prev_end: float | None = None
    for i, leg in enumerate(legs):
        label = leg_label(leg)
        # --- rule 4: times never decrease
        if prev_end is not None and leg.t_start < prev_end - TIME_TOL:
            col.add("time", rid, i, leg.t_start,
                    f"{label} starts at {leg.t_start:.6f} s, before the previous leg ends ({prev_end:.6f} s)")
        if isinstance(leg, Activity) and leg.t_end < leg.t_start - TIME_TOL:
            col.add("time", rid, i, leg.t_start, f"{label} ends at {leg.t_end:.6f} s before it starts "
                                                 f"({leg.t_start:.6f} s)")
        prev_end = leg.t_end if prev_end is None else max(prev_end, leg.t_end)
        # --- removed rigs: nothing after the removal
        if removed is not None and leg.t_end > removed + TIME_TOL:
            col.add("removed", rid, i, leg.t_end,
                    f"{label} ends at {leg.t_end:.3f} s, after the rig was removed at {removed:.3f} s")
        # --- rule 3: legs in order
        if isinstance(leg, Move):
            route.moves.append((i, leg))
            if pos == PARK:
                col.add("leg-order", rid, i, leg.t_start, f"{label} after the rig reached park")
            elif expect[0] != "move":
                col.add("leg-order", rid, i, leg.t_start, f"expected {expect[0]} {expect[1]}, got {label}")
            elif leg.origin != pos:
                col.add("leg-order", rid, i, leg.t_start,
                        f"{label} starts from {leg.origin!r}, but the rig is at {pos!r}")
            if leg.dest != PARK and leg.dest not in targets:
                col.add("leg-order", rid, i, leg.t_start, f"{label}: unknown target {leg.dest!r}")
            pos = leg.dest
            expect = ("end", "") if leg.dest == PARK else ("level", leg.dest)
            continue
        kind, tgt = leg.kind, leg.target
        if tgt not in targets:
            col.add("leg-order", rid, i, leg.t_start, f"{label}: unknown target {tgt!r}")
        elif expect != (kind, tgt):
            want = "nothing (the rig is parked)" if expect[0] == "end" else f"{expect[0]} {expect[1]}"
            col.add("leg-order", rid, i, leg.t_start, f"expected {want}, got {label}")
        pos = tgt
        expect = {"level": ("drill", tgt), "drill": ("delevel", tgt), "delevel": ("move", tgt)}[kind]
        # --- rule 5: durations not below nominal
        if not executed and tgt in targets:
            nominal = {"level": model.level_s, "delevel": model.delevel_s,
                       "drill": instance.drill_time(tgt, model) if tgt in targets else 0.0}[kind]
            if leg.t_end - leg.t_start < nominal - DURATION_TOL:
                col.add("duration", rid, i, leg.t_start,
                        f"{label} lasts {leg.t_end - leg.t_start:.6f} s, below the nominal {nominal:.6f} s")
        if kind == "drill":
            nxt = legs[i + 1] if i + 1 < len(legs) else None
            followed = isinstance(nxt, Activity) and nxt.kind == "delevel" and nxt.target == tgt
            cut = removed is not None and not followed and abs(leg.t_end - removed) <= TIME_TOL
            drills.append(DrillRecord(tgt, rid, i, leg.t_start, leg.t_end, cut))
    # --- end of the route
    if removed is not None:
        if legs and isinstance(legs[-1], Move) and abs(legs[-1].t_end - removed) <= TIME_TOL:
            route.cut_move = len(legs) - 1
        return
    if not legs:
        s, p = route.rig.start, route.rig.park
        dist = math.hypot(s.x - p.x, s.y - p.y)
        dh = angle_diff_deg(s.heading_deg, p.heading_deg)
        if dist > SAME_POSE_M or dh > SAME_POSE_DEG:
            col.add("leg-order", rid, None, None,
                    f"no legs, but the start pose is {dist:.3f} m / {dh:.2f} deg from the park pose "
                    f"(limit {SAME_POSE_M} m, {SAME_POSE_DEG} deg): a move to park is needed")
    elif pos != PARK:
        col.add("leg-order", rid, len(legs) - 1, legs[-1].t_end,
                f"the last leg is {leg_label(legs[-1])}; expected a move to park")


def _check_drills(instance: Instance, drills: list[DrillRecord], col: Collector) -> None:
    """Rules 2 (each hole drilled once), 20 (drill_last) and 21 (forbid)."""
    done: dict[str, list[DrillRecord]] = {}
    for d in drills:
        if not d.cut_short:
            done.setdefault(d.target, []).append(d)
        if not instance.may_drill(d.rig, d.target) and d.target in {t.id for t in instance.targets}:
            col.add("forbid", d.rig, d.leg, d.t_start, f"drills {d.target}, which is forbidden to rig {d.rig}")
    for t in instance.targets:
        got = done.get(t.id, [])
        if not got:
            cut = [d for d in drills if d.target == t.id]
            why = f" (the drill by {cut[0].rig} was cut short by its removal)" if cut else ""
            col.add("drill-once", None, None, None, f"hole {t.id} is never drilled{why}")
        elif len(got) > 1:
            who = ", ".join(f"{d.rig} leg {d.leg}" for d in got)
            col.add("drill-once", got[1].rig, got[1].leg, got[1].t_start,
                    f"hole {t.id} is drilled {len(got)} times ({who}); expected once")
    last = set(instance.rules.drill_last)
    if last:
        others = [d for ds in done.values() for d in ds if d.target not in last]
        if others:
            latest = max(others, key=lambda d: d.t_start)
            for tid in instance.rules.drill_last:
                for d in done.get(tid, []):
                    if d.t_start < latest.t_start - TIME_TOL:
                        col.add("drill-last", d.rig, d.leg, d.t_start,
                                f"{tid} (drill_last) starts drilling at {d.t_start:.3f} s, before "
                                f"{latest.target} ({latest.rig}) at {latest.t_start:.3f} s")


def _check_ttc(plan: Plan, routes: list[RigRoute], col: Collector) -> None:
    """Rule 6: ttc_s is the latest park arrival of the rigs not removed."""
    arrivals = []
    for r in routes:
        if r.removed_at is not None:
            continue
        parks = [m for _, m in r.moves if m.dest == PARK]
        if parks:
            arrivals.append(parks[-1].t_end)
        elif r.plan.legs:
            arrivals.append(r.plan.t_end)  # no park move (a leg-order violation): its last event
        else:
            arrivals.append(0.0)
    expected = max(arrivals, default=0.0)
    if abs(plan.ttc_s - expected) > TTC_TOL:
        col.add("ttc", None, None, None, f"ttc_s is {plan.ttc_s:.6f} s, but the latest park arrival is "
                                         f"{expected:.6f} s (tolerance {TTC_TOL} s)")
