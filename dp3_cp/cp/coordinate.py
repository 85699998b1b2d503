"""Stage 2, coordination: fixed routes made into a verified schedule, or a diagnosis.

Given each rig's holes in order, :func:`route_headings` picks the motion into
every hole (a depth-first search over the hole's grid headings in a preferred
order, the tables' options first, then the oracle around the piles the rig has
drilled by then) and the park leg (:func:`route_dp`: exactly, by dynamic programming; a
route with no chain around its own piles has its order repaired by :mod:`.reorder`
first); :func:`coordinate` times the routes by
precedences (:func:`.timing.time_routes`: the legs, the pile rule, the
drill-last rule and a greedy order of every pair of items that meet in space),
and while the routes and piles hold a cycle (a motion of one rig touching a
hole of another that must be drilled first, both ways round) routes the most
backward motion's rig again around that pile for good. What is left (the
cycle, the blocking rig and hole pairs) goes back to the routing stage.

The search is written by hand: it is a tiny backtracking over at most 8 values
per hole, which no library in the stack provides directly.

Units: seconds; headings are grid indices.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Mapping

from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle, Transition
from ..realise import RigSchedule, Visit
from .arcs import Arcs, Option
from .model import PARK, START
from .peel import peel_order
from .reorder import repair_order
from .timing import Timed, time_routes

PILE_MARGIN_S = 300.0  #: an other rig's pile counts from this long (s) before its earliest drill end
NODE_FACTOR = 30  #: the heading search per rig explores at most this many nodes per hole
ASKS_PER_HOLE = 1.5  #: ... and asks the oracle at most this many new queries per hole

#: the grid headings of a hole in the order to try them: (position in the route, hole id) -> indices
Prefer = Callable[[int, str], list[int]]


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



class Steps:
    """Motions between endpoints that avoid a set of piles: table options first, then the oracle."""

    def __init__(self, arcs: Arcs, oracle: MotionOracle, reuse: bool = False):
        self.arcs, self.oracle, self.reuse = arcs, oracle, reuse
        self.asked: dict[tuple, Option | None] = {}
        self.answers: dict[tuple, list[tuple[frozenset[str], Option | None]]] = {}  # (rig, o, d) -> asked
        self.deepest: dict[str, int] = {}  #: rig -> the furthest position its heading search reached
        #: rig -> every position of its route where :func:`route_dp` found no motion around its piles
        #: (p: from hole p-1 to hole p; 0 the start leg; the route's length the park leg)
        self.stuck: dict[str, list[int]] = {}
        self.failed: str | None = None  #: the last rig for which :func:`coordinate` found no route

    def _scope(self, rig: str, o: Endpoint, d: Endpoint) -> str:
        return self.arcs.group_of[rig] if o.is_hole and d.is_hole else rig

    def options(self, rig: str, o: Endpoint, d: Endpoint, piles: frozenset[str]) -> list[Option]:
        """Known options from ``o`` to any heading of ``d.ref`` (``d.heading`` ignored for holes)."""
        lst = self.arcs.arc_list(self._scope(rig, o, d), o, d)
        return [x for x in lst if x.origin == o and (not d.is_hole or x.dest.ref == d.ref)
                and not (x.touches & piles)]

    def known(self, rig: str, o: Endpoint, d: Endpoint, piles: frozenset[str]) -> bool:
        """Whether the oracle was asked this very query before (asking again costs nothing)."""
        return (rig, o, d, piles) in self.asked

    def ask(self, rig: str, o: Endpoint, d: Endpoint, piles: frozenset[str]) -> Option | None:
        """The oracle's motion from ``o`` to ``d`` around ``piles``, added to the options.

        With ``reuse``, earlier answers for the same motion are reused: a motion found around other
        piles that touches none of ``piles``, or no motion when an earlier query around a subset of
        ``piles`` found none (more piles never open a way)."""
        key = (rig, o, d, piles)
        if key in self.asked:
            return self.asked[key]
        for p, got in self.answers.get(key[:3], ()) if self.reuse else ():
            if got is not None and not (got.touches & piles):
                return got
            if got is None and p <= piles:
                return None
        tr: Transition | None = self.oracle.transition(rig, o, d, piles)
        opt = None
        if tr is not None and not (frozenset(tr.touches) & piles):
            opt = self.arcs.add(self._scope(rig, o, d), tr)[0]
        self.asked[key] = opt
        self.answers.setdefault(key[:3], []).append((piles, opt))
        return opt



def route_headings(instance: Instance, steps: Steps, rig: str, seq: list[str], prefer: Prefer,
                   pile_time: Mapping[str, float] | None = None, deadline: float | None = None,
                   ask_preferred: bool = False, asks: float = math.inf
                   ) -> tuple[list[Option], Option | None] | None:
    """Options along ``seq`` (start leg first) and the park option, by depth-first search over the
    headings of each hole in the order ``prefer(position, hole)`` gives.

    ``pile_time``: the other rigs' holes and when (s) their piles may exist at the earliest; a
    motion leaving at time t avoids those with a time before t + ``PILE_MARGIN_S`` (and the rig's
    own piles). The start leg, driven at 0 s, avoids only the piles with a negative time (there
    before any drilling: :func:`coordinate`'s re-routing). Gives up (None) past ``deadline``
    (``time.monotonic()``). ``ask_preferred``: when the tables hold no option into a hole's most
    preferred heading, ask the oracle for that one before taking the tables' other headings (for
    pruned tables, which may have dropped the straight reverse along the row). ``asks``: new oracle
    queries allowed per hole (each failing one is a full search; 0: the tables alone)."""
    heads = steps.arcs.headings
    model = instance.model_of(rig)
    budget = [NODE_FACTOR * (len(seq) + 1)]
    queries = [asks * (len(seq) + 1)]  # new oracle queries left
    dead: set[tuple[int, Endpoint]] = set()  # (position, endpoint) from which the rest failed once
    everything = frozenset(t.id for t in instance.targets)
    pile_time = pile_time or {}

    def ask(o: Endpoint, d: Endpoint, piles: frozenset[str]) -> Option | None:
        if queries[0] <= 0 and not steps.known(rig, o, d, piles):
            return None
        queries[0] -= 1
        return steps.ask(rig, o, d, piles)

    def park_from(here: Endpoint, t: float) -> Option | None:
        # every pile, or failing that those that may exist by then (the model keeps the leg
        # before the drill ends of the piles it touches)
        park = Endpoint.park(rig)
        early = frozenset(frozenset(seq) | {k for k, tk in pile_time.items() if tk < t + PILE_MARGIN_S}) - {here.ref}
        for piles in (everything - {here.ref}, early):
            opts = steps.options(rig, here, park, piles)
            if opts:
                return min(opts, key=lambda o: o.duration_u)
            got = ask(here, park, piles)
            if got is not None:
                return got
        return None

    def dfs(i: int, here: Endpoint, own: frozenset[str], t: float
            ) -> tuple[list[Option], Option | None] | None:
        if i == len(seq):
            p = park_from(here, t)
            return ([], p) if p is not None else None
        budget[0] -= 1
        steps.deepest[rig] = max(steps.deepest.get(rig, 0), i)
        if deadline is not None and time.monotonic() > deadline:
            budget[0] = -1
        if budget[0] < 0:
            return None
        h = seq[i]
        piles = own | {k for k, tk in pile_time.items() if tk < t + PILE_MARGIN_S} if i else \
            frozenset(k for k, tk in pile_time.items() if tk < 0.0)
        piles = frozenset(piles) - {h}
        if (i, here) in dead:
            return None
        known = steps.options(rig, here, Endpoint.hole(h, 0), piles)
        dwell = model.level_s + instance.drill_time(h, model) + model.delevel_s
        order = [b for b in prefer(i, h) if b in heads[h]]
        # the tables' options for every heading first (free), then the oracle for the headings
        # without one (each failing query costs a full search)
        tries = [min(c, key=lambda o: o.duration_u) for b in order
                 if (c := [o for o in known if o.dest.heading == b])]
        asks = [b for b in order if not any(o.dest.heading == b for o in known)]
        lead = asks[:1] if ask_preferred and asks and asks[0] == order[0] else []  # asked before the tables'
        for o in (*lead, *tries, *asks[len(lead):]):
            if isinstance(o, int):  # a heading to ask the oracle for
                o = ask(here, Endpoint.hole(h, o), piles)
                if o is None:
                    continue
            rest = dfs(i + 1, o.dest, own | {h}, t + o.transition.duration_s + dwell)
            if rest is not None:
                return [o, *rest[0]], rest[1]
            if budget[0] < 0:
                return None
        dead.add((i, here))
        return None

    if not seq:
        return [], None
    return dfs(0, Endpoint.start(rig), frozenset(), 0.0)



OTHER_TOUCH_S = 20.0  #: the heading DP's cost (s) per pile of another rig a motion touches (a precedence)
BLOCKED_S = 1e6  #: ... and per step with no motion around the piles (followed on only to find the next such step)


def route_dp(instance: Instance, steps: Steps, rig: str, seq: list[str], prefer: Prefer,
             avoid: frozenset[str] = frozenset(), asks: int = 0,
             deadline: float | None = None) -> tuple[list[Option], Option | None] | None:
    """Options along ``seq`` (start leg first) and the park option: the fastest chain of heading
    choices (dynamic programming over the holes' grid headings) in which no motion touches a pile
    the rig drilled before it (out of a drill-last hole: every hole not drilled last), nor one of ``avoid``
    (other rigs' holes to keep clear of); a touched
    pile of another rig costs ``OTHER_TOUCH_S``. Exact for the rig's own piles where a search over
    headings is exponential. Hole pairs and legs the tables do not hold, or hold only across the
    piles, are asked of the oracle (two queries for each such pair, the preferred headings first, and
    ``asks`` more; the park leg around the piles is always asked when the tables hold none). None
    when no chain exists: ``steps.deepest[rig]`` is then the position where every chain ended,
    ``steps.stuck[rig]`` every position where no motion avoids the piles (the chain is followed
    through them to find the next).
    No oracle query is asked after ``deadline`` (``time.monotonic()`` s)."""
    arcs = steps.arcs
    heads = arcs.headings
    if not seq:
        return [], None
    mine = set(seq)
    # out of a drill-last hole every other hole is a pile already, whichever rig drilled it
    lasts = set(instance.rules.drill_last)
    others_done = frozenset(t.id for t in instance.targets if t.id not in lasts) if lasts & mine else frozenset()

    def cost(o: Option, drilled: frozenset[str]) -> float:
        if o.touches & drilled or o.touches & avoid:
            return math.inf
        return o.transition.duration_s + OTHER_TOUCH_S * len(o.touches - mine)

    g = arcs.group_of[rig]
    far = sum((i, j) not in arcs.hole[g] for i, j in zip(seq, seq[1:]))
    far += (seq[0] not in arcs.start[rig]) + (seq[-1] not in arcs.park[rig])
    left = [asks + 2 * far]

    def asked(o: Endpoint, d: Endpoint, drilled: frozenset[str], free: bool = False) -> Option | None:
        piles = drilled | avoid
        if left[0] <= 0 and not free and not steps.known(rig, o, d, piles):
            return None
        if deadline is not None and time.monotonic() > deadline and not steps.known(rig, o, d, piles):
            return None
        left[0] -= 1
        return steps.ask(rig, o, d, piles)

    stuck_at: list[int] = []
    # states: heading of the current hole -> (cost, option into it, previous state's heading)
    start = Endpoint.start(rig)
    opts = steps.options(rig, start, Endpoint.hole(seq[0], 0), avoid - {seq[0]})
    state: dict[int, tuple[float, Option]] = {}
    for o in opts:
        c = cost(o, frozenset())
        if c < state.get(o.dest.heading, (math.inf,))[0]:
            state[o.dest.heading] = (c, o)
    if not state:
        for b in prefer(0, seq[0])[:2]:
            if b in heads[seq[0]]:
                o = asked(start, Endpoint.hole(seq[0], b), frozenset())
                if o is not None:
                    state[b] = (cost(o, frozenset()), o)
    layers: list[dict[int, tuple[float, Option, int]]] = [{b: (c, o, -1) for b, (c, o) in state.items()}]
    for p in range(1, len(seq)):
        i, j = seq[p - 1], seq[p]
        drilled = (frozenset(seq[:p]) | (others_done if i in lasts else frozenset())) - {j}
        prev = layers[-1]
        if not prev:
            break
        nxt: dict[int, tuple[float, Option, int]] = {}
        for a, (ca, _, _) in prev.items():
            for o in steps.options(rig, Endpoint.hole(i, a), Endpoint.hole(j, 0), frozenset()):
                c = ca + cost(o, drilled)
                if c < nxt.get(o.dest.heading, (math.inf,))[0]:
                    nxt[o.dest.heading] = (c, o, a)
        if all(v[0] == math.inf for v in nxt.values()):  # the tables hold no chain here around the piles:
            # the oracle, best states and preferred headings first
            for a in sorted(prev, key=lambda h: prev[h][0])[:2]:
                for b in [b for b in prefer(p, j) if b in heads[j]][:2]:
                    o = asked(Endpoint.hole(i, a), Endpoint.hole(j, b), drilled)
                    if o is not None:
                        c = prev[a][0] + cost(o, drilled)
                        if c < nxt.get(b, (math.inf,))[0]:
                            nxt[b] = (c, o, a)
                if nxt:
                    break
        nxt = {b: v for b, v in nxt.items() if v[0] < math.inf}
        if not nxt and prev:  # no motion around the piles here: noted, the chain goes on through the piles
            stuck_at.append(p)
            for a, (ca, _, _) in prev.items():
                for o in steps.options(rig, Endpoint.hole(i, a), Endpoint.hole(j, 0), frozenset()):
                    c = ca + o.transition.duration_s + BLOCKED_S
                    if c < nxt.get(o.dest.heading, (math.inf,))[0]:
                        nxt[o.dest.heading] = (c, o, a)
        layers.append(nxt)
    last = layers[-1] if len(layers) == len(seq) else {}
    drilled = frozenset(seq[:-1]) | (others_done if seq[-1] in lasts else frozenset())
    park = Endpoint.park(rig)
    ends: list[tuple[float, int, Option]] = []
    for a, (ca, _, _) in last.items():
        for o in steps.options(rig, Endpoint.hole(seq[-1], a), park, frozenset()):
            c = cost(o, drilled)
            if c < math.inf:
                ends.append((ca + c, a, o))
    if not ends and last:  # every heading reached, the cheapest first (one leg: a few queries)
        for a in sorted(last, key=lambda h: last[h][0]):
            o = asked(Endpoint.hole(seq[-1], a), park, drilled, free=True)  # one leg: always asked
            if o is not None and cost(o, drilled) < math.inf:
                ends.append((last[a][0] + cost(o, drilled), a, o))
                break
    if not ends:  # the first empty layer is where every chain ended (len(seq): at the park leg)
        stuck_at.append(next((p for p, layer in enumerate(layers) if not layer), len(seq)))
    if stuck_at:
        steps.deepest[rig] = stuck_at[0]
        steps.stuck[rig] = stuck_at
        return None
    total, b, park_opt = min(ends, key=lambda e: e[0])
    chain: list[Option] = []
    for layer in reversed(layers):
        _, o, a = layer[b]
        chain.append(o)
        b = a
    return chain[::-1], park_opt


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
            if found is None and steps.stuck.get(r):  # blocked by its own piles: its order repaired
                stuck, deepest = steps.stuck[r], steps.deepest[r]
                got, how = None, ""
                if not avoid:
                    until = time.monotonic() + REPAIR_S + REPAIR_PER_HOLE_S * len(seq)
                    got, how = repair_order(instance, arcs, r, seq, lambda order: route_dp(
                        instance, steps, r, order, prefer[r], avoid, asks=REPAIR_ASKS, deadline=deadline),
                        lambda: steps.stuck.get(r, []), deadline=min(until, deadline or math.inf)), "repaired"
                if got is None:  # built again backwards from the park pose
                    order = peel_order(instance, steps, r, seq, avoid, asks=PEEL_ASKS, deadline=deadline)
                    chain = route_dp(instance, steps, r, order, prefer[r], avoid, asks=PEEL_ASKS,
                                     deadline=deadline) if order else None
                    got, how = ((order, chain) if chain is not None else None), "peeled"
                if got is not None:
                    seq, found = got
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
        if route(rig):
            got = time_routes(instance, oracle, arcs, space, routes)
            if got.schedules is not None and got.ttc_s < tm.ttc_s - 1.0:
                if log:
                    log(f"timed construction: {rig} routed around {hole}, TTC {tm.ttc_s:.0f} -> {got.ttc_s:.0f} s")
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
        opts[r] = [arcs.add(arcs.group_of[r] if tr.origin.is_hole else r, tr)[0] for tr in into]
        last = trs[-1] if trs else None
        parks[r] = arcs.add(r, last)[0] if last is not None and last.dest.kind == "park" and into else None
    return Construction(seqs, opts, parks, True)


def prefer_routed(heading: Mapping[str, int], size: int) -> Prefer:
    """Headings in the order: the one routed (``heading[hole]``), then by angle from it."""
    def order(_: int, h: str) -> list[int]:
        b = heading.get(h, 0)
        return sorted(range(size), key=lambda k: (min((k - b) % size, (b - k) % size), (k - b) % size))
    return order
