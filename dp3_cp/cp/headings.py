"""Headings along a fixed route: which motion a rig drives into each of its holes.

:class:`Steps` holds the motions between endpoints that avoid a set of piles (the tables'
options first, then the oracle's answers around the piles, remembered). Given one rig's holes in
order, :func:`route_dp` picks the fastest chain of headings in which no motion touches a pile the
rig drilled before it, exactly, by dynamic programming over the holes' grid headings (and says
where no chain exists); :func:`route_headings` is the depth-first search in a preferred order of
headings that the serpentine constructions use (it also keeps clear of the other rigs' piles by
their earliest times). :func:`prefer_routed` is the routing's heading order.

The searches are written by hand: a dynamic programme and a tiny backtracking over at most 8
values per hole, which no library in the stack provides directly.

Units: seconds; headings are grid indices.
"""
from __future__ import annotations

import math
import time
from typing import Callable, Mapping

from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle, Transition
from .arcs import Arcs, Option

PILE_MARGIN_S = 300.0  #: an other rig's pile counts from this long (s) before its earliest drill end
NODE_FACTOR = 30  #: the heading search per rig explores at most this many nodes per hole

#: the grid headings of a hole in the order to try them: (position in the route, hole id) -> indices
Prefer = Callable[[int, str], list[int]]


class Quota:
    """New oracle queries allowed: ``left`` more (``math.inf``: any), none after ``deadline``
    (``time.monotonic()`` s; None: no deadline)."""

    def __init__(self, left: float = math.inf, deadline: float | None = None):
        self.left, self.deadline = left, deadline

    def past(self) -> bool:
        """Whether the deadline has passed."""
        return self.deadline is not None and time.monotonic() > self.deadline

    def late(self) -> bool:
        """Whether no new query may be asked (the count used up, or past the deadline)."""
        return self.left <= 0 or self.past()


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

    def options(self, rig: str, o: Endpoint, d: Endpoint, piles: frozenset[str]) -> list[Option]:
        """Known options from ``o`` to any heading of ``d.ref`` (``d.heading`` ignored for holes)."""
        lst = self.arcs.arc_list(self.arcs.scope(rig, o, d), o, d)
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
            opt = self.arcs.add(self.arcs.scope(rig, o, d), tr)[0]
        self.asked[key] = opt
        self.answers.setdefault(key[:3], []).append((piles, opt))
        return opt

    def ask_within(self, quota: Quota, rig: str, o: Endpoint, d: Endpoint, piles: frozenset[str],
                   free: bool = False) -> Option | None:
        """:meth:`ask` when the query was asked before (no cost) or ``quota`` allows a new one (it is
        counted); ``free``: the count does not apply, the deadline does. None otherwise."""
        if not self.known(rig, o, d, piles):
            if quota.past() or (quota.left <= 0 and not free):
                return None
            quota.left -= 1
        return self.ask(rig, o, d, piles)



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
    quota = Quota(asks * (len(seq) + 1), deadline)  # new oracle queries left (none past the deadline)
    dead: set[tuple[int, Endpoint]] = set()  # (position, endpoint) from which the rest failed once
    everything = frozenset(t.id for t in instance.targets)
    pile_time = pile_time or {}

    def ask(o: Endpoint, d: Endpoint, piles: frozenset[str]) -> Option | None:
        return steps.ask_within(quota, rig, o, d, piles)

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
    quota = Quota(asks + 2 * far, deadline)

    def asked(o: Endpoint, d: Endpoint, drilled: frozenset[str], free: bool = False) -> Option | None:
        return steps.ask_within(quota, rig, o, d, drilled | avoid, free)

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


def facing_away(instance: Instance, arcs: Arcs, hole: str, to: tuple[float, float]) -> list[int]:
    """The allowed grid headings of ``hole``, those facing away from the point ``to`` (m) first: a rig
    backs out of a hole, and backing straight towards the next one is the fastest way there."""
    grid = instance.settings.heading_grid_deg()
    t = instance.target(hole)
    away = math.degrees(math.atan2(t.y - to[1], t.x - to[0]))
    return sorted(arcs.headings[hole], key=lambda a: abs(math.remainder(grid[a] - away, 360.0)))


def nearest_holes(instance: Instance, holes, to: tuple[float, float], n: int) -> list[str]:
    """The ``n`` of ``holes`` nearest to the point ``to`` (m), ties by id."""
    def dist(h: str) -> tuple[float, str]:
        t = instance.target(h)
        return math.hypot(t.x - to[0], t.y - to[1]), h
    return sorted(holes, key=dist)[:n]


def prefer_routed(heading: Mapping[str, int], size: int) -> Prefer:
    """Headings in the order: the one routed (``heading[hole]``), then by angle from it."""
    def order(_: int, h: str) -> list[int]:
        b = heading.get(h, 0)
        return sorted(range(size), key=lambda k: (min((k - b) % size, (b - k) % size), (k - b) % size))
    return order
