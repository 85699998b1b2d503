"""Every rig's route built backwards at once, from the park poses, on one clock.

The routing (:mod:`.route`) chooses the allocation and the order without the piles; when its
routes cross their own piles or each other's, the coordination can only repair them a little
(:mod:`.reorder`, :mod:`.peel`), one rig at a time and inside the allocation it was given. Built
backwards in time, the piles are known exactly: at the end every hole is a pile, and a hole
taken off the end of a rig's route (drilled before everything taken so far) must be left by a
motion, into the hole that rig drills next, that avoids the piles of every hole not taken yet
(they are all drilled earlier) and of the other rigs' holes that their clocks say are drilled by
then; its footprint while drilling must cover none of them either. So no motion of the
plan crosses a pile, whichever rig drilled it, and the allocation comes out of the same
construction.

The rigs take turns by their backward clocks (the one with the least time backwards from the
end takes the next hole; that balances their work), each from the holes whose table motion into
its current hole (or park pose) is clear, preferring one that some hole still left reaches in its
turn (a one-step look-ahead), then the cheapest by: the motion's duration, ``DEGREE_S`` per
neighbour still left (Warnsdorff's rule: the holes with few ways left go first, so that none
is left behind), ``NEAR_S`` when it lies within ``NEAR_LENGTHS`` rig lengths of another rig's
current hole (the rigs keep apart). Drill-last holes are taken first (after them every other
hole is a pile). A rig with no clear motion waits until another has taken a hole (fewer piles);
where the tables hold no clear motion at all, the nearest holes are asked of the oracle around
the piles (``asks`` queries in all). Holes no rig could take are returned first in the route of
the rig whose first hole is nearest (few piles exist when they are drilled) for the coordination
to time or repair.

Written by hand: a list scheduling run backwards, whose feasibility test (the piles at each step
depend on the construction itself) no library in the stack provides.

Units: seconds, metres.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ..instance import Instance
from ..motion.api import Endpoint
from .arcs import Option
from .headings import Steps

DEGREE_S = 20.0  #: cost of each neighbour of a hole still left (s): holes with few ways left go first
NEAR_S = 120.0  #: cost of a hole near another rig's current hole (s)
NEAR_LENGTHS = 1.5  #: ... within this many rig lengths
NEAREST = 3  #: holes left asked of the oracle, the nearest first, when the tables hold no clear motion
ASK_HEADINGS = 2  #: headings of a hole asked of the oracle for one motion


@dataclass
class Backward:
    """Routes built backwards: ``routes`` rig -> holes in drilling order (the holes no rig could take,
    ``rest``, put first in one); ``heading`` hole -> the grid heading it is drilled at; ``moves`` rig ->
    the motions chosen, in drilling order (the last one to the park pose; none into the ``rest``)."""

    routes: dict[str, list[str]]
    heading: dict[str, int]
    rest: list[str]
    moves: dict[str, list[Option]]


def backward_routes(instance: Instance, steps: Steps, *, asks: int = 0, deadline: float | None = None,
                    degree_s: float = DEGREE_S, near_s: float = NEAR_S) -> Backward:
    """Routes of every rig built backwards from the park poses (see the module doc). At most ``asks``
    new oracle queries, none after ``deadline`` (``time.monotonic()`` s)."""
    arcs = steps.arcs
    rigs = [r.id for r in instance.rigs]
    xy = {t.id: (t.x, t.y) for t in instance.targets}
    lasts = set(instance.rules.drill_last)
    left = set(xy)
    into: dict[str, dict[str, list[str]]] = {}  # rig group -> hole -> the holes the tables hold a motion from
    for g, table in arcs.hole.items():
        into[g] = {}
        for i, j in table:
            into[g].setdefault(j, []).append(i)
    degree = {h: 0 for h in xy}  # neighbours still left, of any rig group
    near_of: dict[str, set[str]] = {h: set() for h in xy}
    for g in into:
        for j, srcs in into[g].items():
            near_of[j].update(srcs)
    for h in xy:
        degree[h] = len(near_of[h])
    length = {r.id: instance.models[r.model].length for r in instance.rigs}
    end = {r: Endpoint.park(r) for r in rigs}
    clock = {r: 0.0 for r in rigs}
    taken: dict[str, list[str]] = {r: [] for r in rigs}
    moves: dict[str, list[Option]] = {r: [] for r in rigs}
    heading: dict[str, int] = {}
    pile_until: dict[str, tuple[str, float]] = {}  # hole taken -> (rig, backward time its pile exists until)
    waiting: dict[str, int] = {}  # rig -> holes left when it found nothing (it tries again when fewer)
    budget = [asks]

    def piles(r: str, i: str) -> frozenset[str]:
        """The piles that exist while rig ``r`` leaves hole ``i`` backwards at its clock: the holes left
        (drilled before), the other rigs' holes their clocks drill before, every other hole out of a
        drill-last hole."""
        out = set(left)
        out.update(h for h, (q, until) in pile_until.items() if q != r and until > clock[r])
        if i in lasts:
            out.update(h for h in xy if h not in lasts)
        out.discard(i)
        return frozenset(out)

    def clear(r: str, o: Option, pl: frozenset[str]) -> bool:
        g = arcs.group_of[r]
        return not (o.touches & pl) and not (arcs.dwell_touches[g].get((o.origin.ref, o.origin.heading),
                                                                       frozenset()) & pl)

    def ways_in(r: str, i: str, a: int, pl: frozenset[str]) -> bool:
        """Whether a hole left has a table motion into (``i``, ``a``) around the others' piles, or the
        rig's start leg reaches it (``i`` would be its first hole)."""
        dest = Endpoint.hole(i, a)
        if any(o.dest == dest for o in arcs.start[r].get(i, ())):
            return True
        g = arcs.group_of[r]
        for k in into[g].get(i, ()):
            if k in left and k != i and instance.may_drill(r, k):
                pk = pl - {k}
                if any(o.dest == dest and clear(r, o, pk) for o in arcs.hole[g].get((k, i), ())):
                    return True
        return False

    def options(r: str, pool: set[str]) -> list[Option]:
        """The clear motions of rig ``r`` into its current endpoint out of a hole of ``pool``."""
        e, g = end[r], arcs.group_of[r]
        if e.is_hole:
            src = [(i, arcs.hole[g].get((i, e.ref), ())) for i in into[g].get(e.ref, ()) if i in pool]
        else:
            src = [(i, opts) for i, opts in arcs.park[r].items() if i in pool]
        out = []
        for i, opts in src:
            pl = piles(r, i)
            out += [o for o in opts if o.dest == e and clear(r, o, pl)]
        if out or budget[0] <= 0 or (deadline is not None and time.monotonic() > deadline):
            return out
        to = xy[e.ref] if e.is_hole else (instance.rig(r).park.x, instance.rig(r).park.y)
        for i in sorted(pool, key=lambda h: (math.hypot(xy[h][0] - to[0], xy[h][1] - to[1]), h))[:NEAREST]:
            away = math.degrees(math.atan2(xy[i][1] - to[1], xy[i][0] - to[0]))
            grid = instance.settings.heading_grid_deg()
            for a in sorted(arcs.headings[i], key=lambda k: abs(math.remainder(grid[k] - away, 360.0)))[:ASK_HEADINGS]:
                pl = piles(r, i)
                o = Endpoint.hole(i, a)
                if not steps.known(r, o, e, pl):
                    if budget[0] <= 0:
                        return out
                    budget[0] -= 1
                got = steps.ask(r, o, e, pl)
                if got is not None and clear(r, got, pl):
                    out.append(got)
        return out

    def score(r: str, o: Option) -> tuple:
        i = o.origin.ref
        cost = o.transition.duration_s + degree_s * degree[i]
        for q in rigs:
            if q != r and end[q].is_hole:
                qx, qy = xy[end[q].ref]
                if math.hypot(qx - xy[i][0], qy - xy[i][1]) < NEAR_LENGTHS * length[r]:
                    cost += near_s
        return (not ways_in(r, i, o.origin.heading, piles(r, i)), cost, i, o.origin.heading)

    while left:
        if deadline is not None and time.monotonic() > deadline:
            break
        ready = [r for r in rigs if waiting.get(r, len(left) + 1) > len(left)]
        if not ready:
            break
        r = min(ready, key=lambda q: (clock[q], q))
        pool = {h for h in left if instance.may_drill(r, h)}
        if left & lasts:
            pool &= lasts
        opts = options(r, pool) if pool else []
        if not opts:  # nothing clear now: this rig waits until another has taken a hole
            waiting[r] = len(left)
            others = [clock[q] for q in ready if q != r]
            clock[r] = max(clock[r], min(others)) if others else clock[r]
            continue
        o = min(opts, key=lambda x: score(r, x))
        i = o.origin.ref
        model = instance.models[instance.rig(r).model]
        t_move = clock[r] + o.transition.duration_s
        clock[r] = t_move + instance.dwell_time(i, model)
        pile_until[i] = (r, t_move)
        left.discard(i)
        for k in near_of[i]:
            if i in near_of[k]:
                degree[k] -= 1
        taken[r].append(i)
        moves[r].append(o)
        heading[i] = o.origin.heading
        end[r] = o.origin
        waiting.clear()
    routes = {r: taken[r][::-1] for r in rigs}
    rest = sorted(left)
    for h in rest:  # holes no rig took: first in the route whose first hole is nearest
        def dist(r: str) -> float:
            p = xy[routes[r][0]] if routes[r] else (instance.rig(r).start.x, instance.rig(r).start.y)
            return math.hypot(p[0] - xy[h][0], p[1] - xy[h][1])
        allowed = [r for r in rigs if instance.may_drill(r, h)]
        if allowed:
            routes[min(allowed, key=lambda r: (dist(r), r))].insert(0, h)
    return Backward(routes, heading, rest, {r: m[::-1] for r, m in moves.items()})
