"""Order repair: one rig's holes put in an order whose motions avoid the rig's own piles.

The routing (:mod:`.route`) sees each hole pair's fastest motion but not which
piles exist when the rig drives it, so a route may leave a hole only across a
pile the rig made before (a neighbour it drilled earlier blocks every way of
backing out). Before such a route goes back to the routing, this repair moves
single holes of the rig's own route: the hole a chain of motions cannot reach,
the hole it cannot leave, or a pile that closes its way out, each tried at the
positions near where it was, and the stretches of the route that begin or end
beside the blocked step driven the other way round. Every candidate order is
scored by the exact heading search of :func:`.headings.route_dp` (the caller
bounds its oracle queries; a move that makes more than ``NEW_FAR`` hole pairs
the tables do not hold is not tried): a full chain is scored by its driving
time; otherwise by how many steps are still blocked and how far the chain
gets. The best is kept and the repair goes on from it, at most ``ROUNDS``
times.

Written by hand: a local search over one rig's order with a problem-specific
feasibility test (the heading search), which the routing library cannot take
as a constraint.

Units: seconds.
"""
from __future__ import annotations

import time
from typing import Callable

from ..instance import Instance
from .arcs import Arcs, Option

WINDOW = 6  #: a moved hole is tried at most this many positions either side of where it was
NEW_FAR = 2  #: hole pairs beyond the tables a move may make (each asked of the oracle)
ROUNDS = 6  #: moves at most (each the best of its round)

#: the heading search of one order: order -> (options along it, park option) or None
Chain = Callable[[list[str]], "tuple[list[Option], Option | None] | None"]


def repair_order(instance: Instance, arcs: Arcs, rig: str, seq: list[str], chain: Chain,
                 stuck: Callable[[], list[int]], deadline: float | None = None
                 ) -> tuple[list[str], tuple[list[Option], Option | None]] | None:
    """A reordering of ``seq`` (rig ``rig``'s holes) whose heading chain exists, with that chain, or
    None. ``chain`` runs the heading search on an order, ``stuck()`` then gives the positions where
    its last call found no motion around the piles (p: from hole p-1 to hole p; the order's length:
    the park leg). Drill-last holes stay at the end; stops past ``deadline``
    (``time.monotonic()`` s)."""
    last = set(instance.rules.drill_last)
    held = arcs.hole[arcs.group_of[rig]]
    far = {(a, b) for a, b in zip(seq, seq[1:]) if (a, b) not in held}

    def allowed(order: list[str]) -> bool:
        tail = [h in last for h in order]
        if tail != sorted(tail):  # drill-last holes only at the end
            return False
        return sum((a, b) not in held and (a, b) not in far for a, b in zip(order, order[1:])) <= NEW_FAR

    def score(order: list[str]):
        got = chain(order)
        if got is not None:
            return (0, 0, _drive_s(got)), got
        at = stuck()
        return (1, len(at), -(at[0] if at else 0)), None

    current = list(seq)
    best, got = score(current)  # with the repair's own oracle queries the order may do as it is
    if got is not None:
        return current, got
    for _ in range(ROUNDS):
        at = stuck()
        if not at:
            return None
        p = at[0]
        movers = {current[q] for q in (p - 1, p) if 0 <= q < len(current)}
        if 0 < p <= len(current):  # the piles that close the way out of the hole before
            movers |= set(exit_blockers(arcs, rig, current[p - 1], frozenset(current[:p - 1]))[:2])
        found = None
        for order in _moves(current, p, movers):
            if deadline is not None and time.monotonic() > deadline:
                return None
            if not allowed(order):
                continue
            s, got = score(order)
            if s < best:
                best, found = s, (order, got)
        if found is None:
            return None
        current = found[0]
        if found[1] is not None:
            return current, found[1]
        chain(current)  # so that stuck() speaks of the kept order
    return None


def _moves(order: list[str], p: int, movers: set[str]):
    """Orders one move from ``order``: each hole of ``movers`` taken out and put back at a position
    within ``WINDOW`` of where it was or of ``p``; each stretch that begins or ends next to ``p``
    (at most ``WINDOW`` holes on from it) driven the other way round."""
    n = len(order)
    for h in sorted(movers, key=order.index):
        k = order.index(h)
        rest = order[:k] + order[k + 1:]
        for q in sorted({*range(max(0, k - WINDOW), min(n - 1, k + WINDOW) + 1),
                         *range(max(0, p - WINDOW), min(n - 1, p + WINDOW) + 1)} - {k}):
            yield rest[:q] + [h] + rest[q:]
    spans = {(a, b) for a in (p - 1, p) for b in range(a + 1, min(n, a + WINDOW + 1))}
    spans |= {(a, b) for b in (p - 1, p) for a in range(max(0, b - WINDOW), b)}
    spans |= {(a, n - 1) for a in range(max(0, p - WINDOW), p + 1)}  # the rest of the route
    for a, b in sorted(spans):
        if 0 <= a < b < n:
            yield order[:a] + order[a:b + 1][::-1] + order[b + 1:]


def exit_blockers(arcs: Arcs, rig: str, hole: str, piles: frozenset[str]) -> list[str]:
    """Holes among ``piles`` whose piles block every table motion out of ``hole`` (to another hole or to
    ``rig``'s park pose, at any heading), the fewest that leave one motion free; empty when one is
    free already."""
    g = arcs.group_of[rig]
    hits = [o.touches & piles for (i, j), opts in arcs.hole[g].items() if i == hole and j not in piles
            for o in opts]
    hits += [o.touches & piles for o in arcs.park[rig].get(hole, [])]
    if not hits or not all(hits):
        return []
    return sorted(min(hits, key=lambda h: (len(h), sorted(h))))


def _drive_s(got: tuple[list[Option], Option | None]) -> float:
    """Driving time (s) of a chain and its park leg."""
    opts, park = got
    return sum(o.transition.duration_s for o in opts) + (park.transition.duration_s if park is not None else 0.0)
