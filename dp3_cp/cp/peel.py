"""Peeling: one rig's holes put in an order built backwards from its park pose, so that no motion
crosses a pile the rig made before it.

A route whose order the routing chose without the piles (:mod:`.route`) may leave no way
around them that a few moves repair (:mod:`.reorder`): a hole boxed in by holes drilled
earlier, a park pose behind the rows. Built backwards, the rig cannot box itself in: the last
hole is one whose motion to the park pose avoids the piles of all the others; the one before
it, one whose motion into that hole (at the heading that motion left it with) avoids the piles
of all the holes still left; and so on. The motions come from the tables; a step of the given
order beyond them, and a park leg the tables hold none of around the piles, are asked of the
oracle (``asks`` queries in all). Each step prefers a hole that some hole still left reaches
(a one-step look-ahead), then the latest in the given order (so that a routed order that
already avoids the piles comes back unchanged, and one that does not is bent only where it must
be), then the fastest motion (a pile of another rig costing ``OTHER_TOUCH_S`` more, as in the
heading DP). It is a depth-first search over those choices, at most ``NODES`` steps per hole;
when it finds no full order, the deepest one it reached is kept and the holes it did not reach
go first, in the given order (few piles exist yet when the rig drives them). Drill-last holes
stay at the end (out of one, every other hole is a pile). The heading DP
(:func:`.headings.route_dp`) then picks the headings along the order exactly.

Written by hand: a small search with a feasibility test particular to this problem (the piles
that exist at each step depend on the order itself), which no library in the stack provides.

Units: seconds.
"""
from __future__ import annotations

import time

from ..instance import Instance
from ..motion.api import Endpoint
from .arcs import Arcs, Option
from .headings import OTHER_TOUCH_S, Quota, Steps, facing_away, nearest_holes

NEAREST = 2  #: holes left asked of the oracle, the nearest first, where the tables hold no way around the piles
ASK_HEADINGS = 2  #: headings of a hole asked of the oracle for one motion
NODES = 8  #: steps the search may take per hole before it settles for the deepest order it reached


def peel_order(instance: Instance, steps: Steps, rig: str, holes: list[str],
               avoid: frozenset[str] = frozenset(), asks: int = 0,
               deadline: float | None = None) -> list[str] | None:
    """``holes`` (rig ``rig``'s, in the order routed) in a drilling order built backwards from the
    park pose, in which each hole's motion to the one after it (the last's to the park pose)
    avoids the piles of the holes before it and ``avoid``, as far back as the search got (the
    holes it did not reach first); None when not even the last hole was found. At most ``asks``
    new oracle queries, none after ``deadline`` (``time.monotonic()`` s)."""
    if not holes:
        return []
    arcs = steps.arcs
    table = arcs.hole[arcs.group_of[rig]]
    mine = set(holes)
    lasts = set(instance.rules.drill_last)
    others_done = frozenset(t.id for t in instance.targets if t.id not in lasts)
    into: dict[str, list[str]] = {}  # hole -> the rig's holes the tables hold a motion from
    for i, j in table:
        if i in mine and j in mine:
            into.setdefault(j, []).append(i)
    xy = {t.id: (t.x, t.y) for t in instance.targets}
    pos = {h: k for k, h in enumerate(holes)}
    park = instance.rig(rig).park
    quota = Quota(asks, deadline)

    def piles(i: str, remaining: set[str]) -> frozenset[str]:
        out = frozenset(remaining - {i}) | avoid
        return out | others_done if i in lasts else out

    def cost(o: Option) -> float:
        return o.transition.duration_s + OTHER_TOUCH_S * len(o.touches - mine)

    def asked(i: str, dest: Endpoint, pl: frozenset[str]) -> Option | None:
        """The oracle's fastest motion out of ``i`` into ``dest`` around ``pl`` (its first
        ``ASK_HEADINGS`` headings, those facing away from ``dest`` first)."""
        best = None
        for a in facing_away(instance, arcs, i, at(dest))[:ASK_HEADINGS]:
            got = steps.ask_within(quota, rig, Endpoint.hole(i, a), dest, pl)
            if got is not None and (best is None or cost(got) < cost(best)):
                best = got
        return best

    def at(dest: Endpoint) -> tuple[float, float]:
        return xy[dest.ref] if dest.is_hole else (park.x, park.y)

    def ways_in(i: str, a: int, remaining: set[str]) -> bool:
        """Whether a hole of ``remaining`` has a table motion into (``i``, ``a``) around the piles
        of the others (``remaining`` is empty: the start leg, asked later)."""
        dest = Endpoint.hole(i, a)
        return not remaining or any(_into(arcs, rig, k, dest, piles(k, remaining))
                                    for k in into.get(i, ()) if k in remaining)

    def candidates(dest: Endpoint, remaining: set[str]) -> list[tuple[bool, int, float, str, Option]]:
        """The motions into ``dest`` out of the holes left that avoid the others' piles: those
        whose origin a hole left still reaches first, then the latest in the given order, then
        the fastest."""
        pool = remaining & lasts or remaining  # drill-last holes are peeled first
        if not pool:
            return []
        if dest.is_hole:
            near = [i for i in into.get(dest.ref, ()) if i in pool]
        else:
            near = [i for i in pool if i in arcs.park[rig]]
        best: dict[tuple[str, int], Option] = {}
        for i in near:
            for o in _into(arcs, rig, i, dest, piles(i, remaining)):
                k = (i, o.origin.heading)
                if k not in best or cost(o) < cost(best[k]):
                    best[k] = o
        ask = []
        prev = holes[pos[dest.ref] - 1] if dest.is_hole and pos[dest.ref] > 0 else None
        if prev in pool and prev not in near:  # the given order's step beyond the tables
            ask.append(prev)
        if not best:  # the tables hold no way: the nearest holes left asked
            ask += nearest_holes(instance, pool, at(dest), NEAREST)
        for i in dict.fromkeys(ask):
            o = asked(i, dest, piles(i, remaining))
            if o is not None:
                best[(i, o.origin.heading)] = o
        out = [(not ways_in(i, a, remaining - {i}), -pos[i], cost(o), i, o) for (i, a), o in best.items()]
        return sorted(out, key=lambda c: c[:4])

    # a depth-first search backwards, the candidates in that order, at most NODES steps per hole;
    # when it finds no full order, the deepest it reached, the holes still left first in the given
    # order (few piles exist yet when the rig drives them)
    remaining = set(holes)
    order: list[str] = []
    deepest: list[str] = []
    stack = [iter(candidates(Endpoint.park(rig), remaining))]
    budget = NODES * (len(holes) + 1)
    while stack and remaining:
        nxt = next(stack[-1], None)
        if nxt is None:  # every candidate here failed: one step back
            stack.pop()
            if order:
                remaining.add(order.pop())
            continue
        budget -= 1
        if budget < 0 or (deadline is not None and time.monotonic() > deadline):
            break
        *_, i, o = nxt
        order.append(i)
        remaining.discard(i)
        if len(order) > len(deepest):
            deepest = list(order)
        stack.append(iter(candidates(o.origin, remaining)))
    if remaining:
        order = deepest
    if not order:
        return None
    return [h for h in holes if h not in order] + order[::-1]


def _into(arcs: Arcs, rig: str, i: str, dest: Endpoint, piles: frozenset[str]) -> list[Option]:
    """The options of ``arcs`` out of hole ``i`` (any heading) into ``dest`` (its heading as it is)
    that touch none of ``piles``."""
    origin = Endpoint.hole(i, 0)
    return [o for o in arcs.arc_list(arcs.scope(rig, origin, dest), origin, dest)
            if o.origin.ref == i and o.dest == dest and not (o.touches & piles)]
