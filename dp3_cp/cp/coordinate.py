"""Stage 2, coordination: fixed routes made into a verified schedule, or a diagnosis.

Given each rig's holes in order, the headings along each route come from
:mod:`.headings` (:func:`~.headings.route_dp`: exactly, by dynamic programming,
never over the rig's own piles); a route with no such chain has its order
repaired by :mod:`.reorder` first, and failing that is built again backwards by
:mod:`.peel`. :func:`coordinate` times the routes by precedences
(:func:`.timing.time_routes`: the legs, the pile rule, the drill-last rule and a
greedy order of every pair of items that meet in space); while the routes and
piles hold a cycle (a motion of one rig touching a hole of another that must be
drilled first, both ways round) it routes the most backward motion's rig again
around that pile for good; once timed, a rig that waits for another to drive over
one of its holes has the other's route taken around that hole when that shortens
the plan. What is left (the cycle, the blocking rig and hole pairs) goes back to
the routing stage.

Units: seconds; headings are grid indices.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Mapping

from ..instance import Instance
from ..motion.api import MotionOracle, Transition
from ..realise import RigSchedule, Visit
from .arcs import Arcs, Option
from .headings import Prefer, Steps, route_dp, route_headings
from .model import PARK, START
from .peel import peel_order
from .reorder import repair_order
from .timing import Timed, time_routes

ASKS_PER_HOLE = 1.5  #: new oracle queries per hole when the tables alone give a rig no route


@dataclass
class Construction:
    """Per rig: holes in drilling order, the option driven into each, and the park option."""

    sequences: dict[str, list[str]]
    options: dict[str, list[Option]]
    park: dict[str, Option | None]
    complete: bool

    def hint(self, instance: Instance, arcs: Arcs) -> dict[str, int]:
        """CP-SAT hint values by model variable name (arcs, skips, headings, options)."""
        hint: dict[str, int] = {}
        for rig in instance.rigs:
            r, g = rig.id, arcs.group_of[rig.id]
            seq = self.sequences.get(r, [])
            for t in instance.targets:
                if instance.may_drill(r, t.id):
                    hint[f"skip_{r}_{t.id}"] = 0 if t.id in seq else 1
            nodes = [START, *seq, PARK]
            for a, b in zip(nodes[:-1], nodes[1:]):
                hint[f"x_{r}_{a}_{b}"] = 1
            for k, o in enumerate(self.options.get(r, [])):
                hint[f"o_{r if k == 0 else g}_{o.name}"] = 1
                hint[f"h_{o.dest.ref}_{o.dest.heading}"] = 1
            if self.park.get(r) is not None and seq:
                hint[f"o_{r}_{self.park[r].name}"] = 1
        return hint

    def routes(self) -> dict[str, tuple[list[str], list[Option], Option | None]]:
        """Rig -> (holes in order, the option into each, the park option), as
        :func:`.timing.time_routes` reads them."""
        return {r: (list(seq), list(self.options.get(r, [])), self.park.get(r)) for r, seq in self.sequences.items()}

    def schedules(self, instance: Instance) -> list[RigSchedule]:
        """No-wait schedules (every rig starts at 0 s, legs back to back at the options' durations
        and nominal dwell) for :func:`realise`, which reads the piles off these times."""
        out = []
        for r, seq in self.sequences.items():
            model = instance.model_of(r)
            visits, t = [], 0.0
            for o in self.options[r]:
                level = t + o.transition.duration_s
                visits.append(Visit(o.dest.ref, o.dest.heading, t, level, transition=o.transition))
                t = level + model.level_s + instance.drill_time(o.dest.ref, model) + model.delevel_s
            park = self.park.get(r)
            out.append(RigSchedule(r, tuple(visits), t, park.transition if park is not None else None))
        return out



REPAIR_S, REPAIR_PER_HOLE_S = 1.0, 0.05  #: an order repair of a route may take this long (s, and s per hole)
REPAIR_ASKS = 4  #: ... and ask the oracle this many new queries per order it tries
PEEL_ASKS = 12  #: new oracle queries of a route built again backwards (:mod:`.peel`), and of its heading DP
REPAIRS = 40  #: re-routings at most while breaking the pile cycles of one timed construction
BATCHES = 4  #: ... of which rounds that route every rig around all the piles its no-wait times break
WAIT_REPAIRS = 6  #: routes tried around a pile another rig waits for, once the routes are timed
WAIT_SLACK = 0.05  #: ... while the TTC is more than this share above the no-wait TTC


def coordinate(instance: Instance, oracle: MotionOracle, arcs: Arcs, space, cand: dict[str, list[str]],
               prefer: Mapping[str, Prefer], deadline: float | None = None, log=None,
               steps: Steps | None = None, asks: float = ASKS_PER_HOLE, dp: bool = False
               ) -> tuple[Construction, Timed] | Timed | None:
    """Routes for ``cand`` (rig -> holes in order; headings tried in the order of ``prefer[rig]``)
    timed by :func:`.timing.time_routes`, without CP-SAT: the heading search first avoids each
    rig's own piles only; while the precedences of the routes and piles have a cycle (a motion of
    one rig touching a hole of another that must be drilled first, both ways round), the most
    backward motion's rig is routed again around that pile for good. Returns ``(Construction,
    Timed)`` with the schedules; the last :class:`Timed` (its ``cycle`` and ``blocking`` name the
    rigs and holes that block each other) when the cycles could not be broken; None when a rig
    has no route at all (``steps.failed`` then names it, ``steps.deepest`` where its search got
    stuck) or past ``deadline`` (``time.monotonic()``). ``asks``: new oracle queries per hole
    when the tables alone give a rig no route (0: fail fast, for a routing loop to re-route).
    ``dp``: headings by :func:`route_dp` (exact for the rig's own piles) instead of the
    depth-first search in the order of ``prefer``."""
    steps = steps or Steps(arcs, oracle, reuse=True)
    forced: dict[str, set[str]] = {r.id: set() for r in instance.rigs}
    routes: dict[str, tuple] = {}

    def route(r: str) -> bool:
        seq = cand.get(r, [])
        pile_time = {h: -math.inf for h in forced[r]}
        if dp:
            avoid = frozenset(forced[r])
            found = route_dp(instance, steps, r, seq, prefer[r], avoid,
                             asks=int(asks * (len(seq) + 1)), deadline=deadline)
            if found is None and steps.stuck.get(r):  # blocked by its own piles: a new order
                stuck, deepest = steps.stuck[r], steps.deepest[r]
                got = _new_order(instance, steps, r, seq, prefer[r], avoid, deadline)
                if got is not None:
                    seq, found, how = got
                    cand[r] = seq
                    if log:
                        log(f"coordination: {r}'s order {how} around its piles")
                else:  # what the routing is told is about its own order
                    steps.stuck[r], steps.deepest[r] = stuck, deepest
        else:
            found = route_headings(instance, steps, r, seq, prefer[r], pile_time, deadline, asks=0.0)
        if found is None and asks > 0 and not dp:  # the tables alone do not do: ask the oracle
            found = route_headings(instance, steps, r, seq, prefer[r], pile_time, deadline, ask_preferred=True,
                                   asks=asks)
        if found is None:
            steps.failed = r
            return False
        routes[r] = (list(seq), found[0], found[1])
        return True

    steps.stuck = {}
    if not all([route(r.id) for r in instance.rigs] if dp else (route(r.id) for r in instance.rigs)):
        return None  # with ``dp`` every rig routed, so that ``steps.stuck`` names every place at once
    tried: set[tuple[str, str]] = set()
    batches = 0
    for _ in range(REPAIRS + 1):
        if deadline is not None and time.monotonic() > deadline:
            steps.failed, steps.stuck = None, {}  # out of time: no rig to blame
            return None
        tm = time_routes(instance, oracle, arcs, space, routes)
        if tm.schedules is not None:
            tm = _fewer_waits(instance, oracle, arcs, space, routes, cand, tm, forced, route, deadline, log)
            snake = Construction({r: v[0] for r, v in routes.items()}, {r: v[1] for r, v in routes.items()},
                               {r: v[2] for r, v in routes.items()}, True)
            return snake, tm
        if tm.blocking and batches < BATCHES:
            # every pile the no-wait times break at once, per rig; a rig that cannot route around
            # all of its own keeps its route (the single repairs below then take over)
            batches += 1
            by_rig: dict[str, set[str]] = {}
            for rig, hole in tm.backward:
                if (rig, hole) not in tried:
                    by_rig.setdefault(rig, set()).add(hole)
            moved = 0
            for rig, holes in by_rig.items():
                keep = set(forced[rig])
                forced[rig] |= holes
                if route(rig):
                    moved += 1
                    tried.update((rig, h) for h in holes)
                else:
                    forced[rig] = keep
            if log:
                log(f"timed construction: {sum(map(len, by_rig.values()))} piles broken by the no-wait times; "
                    f"{moved} of {len(by_rig)} rigs routed around theirs")
            if moved:
                continue
        for rig, hole in tm.blocking:
            if (rig, hole) in tried:
                continue
            tried.add((rig, hole))
            forced[rig].add(hole)
            if log:
                log(f"timed construction: {rig} routed around {hole} ({'; '.join(tm.cycle[:2])})")
            if route(rig):
                break
            forced[rig].discard(hole)
        else:
            if log:
                log(f"timed construction: a cycle left ({'; '.join(tm.cycle[:4])})")
            return tm
    return tm


def _new_order(instance: Instance, steps: Steps, r: str, seq: list[str], prefer: Prefer,
               avoid: frozenset[str], deadline: float | None
               ) -> tuple[list[str], tuple[list[Option], Option | None], str] | None:
    """Rig ``r``'s holes ``seq`` in an order whose heading chain avoids its own piles and ``avoid``,
    with that chain and how it was found: the order repaired (:mod:`.reorder`, only when nothing is
    to be avoided, at most ``REPAIR_S`` + ``REPAIR_PER_HOLE_S`` per hole), else built again backwards
    from the park pose (:mod:`.peel`); None when neither gives one."""
    if not avoid:
        until = time.monotonic() + REPAIR_S + REPAIR_PER_HOLE_S * len(seq)
        got = repair_order(instance, steps.arcs, r, seq, lambda order: route_dp(
            instance, steps, r, order, prefer, avoid, asks=REPAIR_ASKS, deadline=deadline),
            lambda: steps.stuck.get(r, []), deadline=min(until, deadline or math.inf))
        if got is not None:
            return got[0], got[1], "repaired"
    order = peel_order(instance, steps, r, seq, avoid, asks=PEEL_ASKS, deadline=deadline)
    chain = route_dp(instance, steps, r, order, prefer, avoid, asks=PEEL_ASKS, deadline=deadline) if order else None
    return (order, chain, "peeled") if chain is not None else None


def _fewer_waits(instance: Instance, oracle: MotionOracle, arcs: Arcs, space, routes: dict[str, tuple],
                 cand: dict[str, list[str]], tm: Timed, forced: dict[str, set[str]], route: Callable[[str], bool],
                 deadline: float | None, log=None) -> Timed:
    """Timed routes with fewer waits: while a rig waits for another to drive over one of its holes
    (a pile precedence the no-wait times break, ``tm.backward``, the most backward first), that
    rig's route goes around the hole instead, kept when the TTC drops; at most ``WAIT_REPAIRS``
    tries, none past ``deadline``. ``routes``, ``cand`` and ``forced`` end as the kept routes have them."""
    tried: set[tuple[str, str]] = set()
    for _ in range(WAIT_REPAIRS):
        if tm.ttc_s is None or tm.ttc_s <= (1.0 + WAIT_SLACK) * tm.nowait_ttc_s:
            break
        if deadline is not None and time.monotonic() > deadline:
            break
        todo = [x for x in tm.backward if x not in tried]
        if not todo:
            break
        rig, hole = todo[0]
        tried.add((rig, hole))
        keep = routes.get(rig)
        forced[rig].add(hole)
        got = time_routes(instance, oracle, arcs, space, routes) if route(rig) else None
        better = got is not None and got.schedules is not None and got.ttc_s < tm.ttc_s - 1.0
        if log:
            log(f"timed construction: {rig} around {hole}: " + (
                "no route" if got is None else "no times (a cycle)" if got.schedules is None else
                f"TTC {tm.ttc_s:.0f} -> {got.ttc_s:.0f} s" + ("" if better else ", not kept")))
        if better:
            tm = got
            continue
        forced[rig].discard(hole)
        if keep is not None:
            routes[rig] = keep
            cand[rig] = list(keep[0])
    return tm


def construction_of(instance: Instance, arcs: Arcs, transitions: Mapping[str, list[Transition]]) -> Construction:
    """The :class:`Construction` a realised plan drove (``Realised.transitions``: per rig its
    motions in order), its motions made options of ``arcs`` where they are not yet."""
    seqs, opts, parks = {}, {}, {}
    for rig in instance.rigs:
        r = rig.id
        trs = transitions.get(r, [])
        into = [tr for tr in trs if tr.dest.is_hole]
        seqs[r] = [tr.dest.ref for tr in into]
        opts[r] = [arcs.add(arcs.scope(r, tr.origin, tr.dest), tr)[0] for tr in into]
        last = trs[-1] if trs else None
        parks[r] = arcs.add(r, last)[0] if last is not None and last.dest.kind == "park" and into else None
    return Construction(seqs, opts, parks, True)
