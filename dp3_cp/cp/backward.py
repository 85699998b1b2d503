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
turn (a one-step look-ahead; a hole only the rig's start leg reaches would end its route, so
it comes after those), then the cheapest by: the motion's duration, ``DEGREE_S`` per
neighbour still left (Warnsdorff's rule: the holes with few ways left go first, so that none
is left behind), ``NEAR_S`` when it lies within ``NEAR_LENGTHS`` rig lengths of another rig's
current hole (the rigs keep apart). Drill-last holes are taken first (after them every other
hole is a pile). A rig with no clear motion into its current hole turns there (that hole at another heading, if its
motion out still clears the piles of then and some clear motion leads into it), else waits until
another has taken a hole (fewer piles);
where the tables hold no clear motion at all, the nearest holes are asked of the oracle around
the piles (``asks`` queries in all). When no rig has a clear motion, the table motion over the
fewest piles is taken (``forced``: the coordination's order repairs mend those routes); holes no
rig could take at all are returned first in the route of the rig whose first hole is nearest (few
piles exist when they are drilled).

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
OWNER_S = 600.0  #: cost of a hole an allocation given gives to another rig (s)
NEAREST = 3  #: holes left asked of the oracle, the nearest first, when the tables hold no clear motion
ASK_HEADINGS = 2  #: headings of a hole asked of the oracle for one motion


@dataclass
class Backward:
    """Routes built backwards: ``routes`` rig -> holes in drilling order (the holes no rig could take,
    ``rest``, put first in one); ``heading`` hole -> the grid heading it is drilled at; ``moves`` rig ->
    the motions chosen, in drilling order (the last one to the park pose; none into the ``rest``);
    ``forced`` the holes left by a motion over piles, taken when no rig had a clear one."""

    routes: dict[str, list[str]]
    heading: dict[str, int]
    rest: list[str]
    moves: dict[str, list[Option]]
    forced: list[str]


def backward_routes(instance: Instance, steps: Steps, *, asks: int = 0, deadline: float | None = None,
                    degree_s: float = DEGREE_S, near_s: float = NEAR_S,
                    owner: dict[str, str] | None = None, owner_s: float = OWNER_S) -> Backward:
    """Routes of every rig built backwards from the park poses (see the module doc). At most ``asks``
    new oracle queries, none after ``deadline`` (``time.monotonic()`` s). ``owner`` (hole -> rig, an
    allocation such as the routing's): a hole taken by another rig costs ``owner_s`` more."""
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
    forced: list[str] = []  # holes taken by a motion over piles (no rig had a clear one)
    step_of: dict[str, int] = {}  # hole -> when it was taken (0 first)

    memo: dict[tuple[str, str], frozenset[str]] = {}  # (rig, hole) -> its piles, for one step

    def piles(r: str, i: str) -> frozenset[str]:
        """The piles that exist while rig ``r`` leaves hole ``i`` backwards at its clock: the holes left
        (drilled before), the other rigs' holes their clocks drill before, every other hole out of a
        drill-last hole."""
        if (r, i) not in memo:
            out = set(left)
            out.update(h for h, (q, until) in pile_until.items() if q != r and until > clock[r])
            if i in lasts:
                out.update(h for h in xy if h not in lasts)
            out.discard(i)
            memo[(r, i)] = frozenset(out)
        return memo[(r, i)]

    def clear(r: str, o: Option, pl: frozenset[str]) -> bool:
        g = arcs.group_of[r]
        return not (o.touches & pl) and not (arcs.dwell_touches[g].get((o.origin.ref, o.origin.heading),
                                                                       frozenset()) & pl)

    def ways_in(r: str, i: str, a: int, pl: frozenset[str]) -> int:
        """How (``i``, ``a``) can be reached: 0 by a table motion out of a hole left around the
        others' piles, 1 only by the rig's start leg (``i`` would be its first hole), 2 not at all."""
        dest = Endpoint.hole(i, a)
        g = arcs.group_of[r]
        for k in into[g].get(i, ()):  # (a hole's options and footprint never touch its own pile)
            if k in left and k != i and instance.may_drill(r, k):
                if any(o.dest == dest and clear(r, o, pl) for o in arcs.hole[g].get((k, i), ())):
                    return 0
        return 1 if any(o.dest == dest for o in arcs.start[r].get(i, ())) else 2

    def pool_of(r: str) -> set[str]:
        """The holes rig ``r`` may take next: those left it may drill, the drill-last ones first."""
        pool = {h for h in left if instance.may_drill(r, h)}
        return pool & lasts if left & lasts else pool

    def table_options(r: str, pool: set[str]) -> list[Option]:
        """The table motions of rig ``r`` into its current endpoint out of a hole of ``pool``."""
        e, g = end[r], arcs.group_of[r]
        if e.is_hole:
            src = [arcs.hole[g].get((i, e.ref), ()) for i in into[g].get(e.ref, ()) if i in pool]
        else:
            src = [opts for i, opts in arcs.park[r].items() if i in pool]
        return [o for opts in src for o in opts if o.dest == e]

    def crossed(r: str, o: Option) -> int:
        """How many piles a motion of rig ``r`` and its footprint while drilling touch."""
        pl = piles(r, o.origin.ref)
        dwell = arcs.dwell_touches[arcs.group_of[r]].get((o.origin.ref, o.origin.heading), frozenset())
        return len(o.touches & pl) + len(dwell & pl)

    def options(r: str, pool: set[str]) -> list[Option]:
        """The clear motions of rig ``r`` into its current endpoint out of a hole of ``pool``."""
        e = end[r]
        out = [o for o in table_options(r, pool) if clear(r, o, piles(r, o.origin.ref))]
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
                    if budget[0] <= 0 or (deadline is not None and time.monotonic() > deadline):
                        return out
                    budget[0] -= 1
                got = steps.ask(r, o, e, pl)
                if got is not None and clear(r, got, pl):
                    out.append(got)
        return out

    def turned(r: str) -> list[Option]:
        """When nothing clear leads into rig ``r``'s current hole: its last hole taken at another
        heading whose motion out and footprint clear the piles of then (the holes taken since by the
        other rigs included), if some clear motion leads into that one; its options (the rig turned)."""
        if not moves[r] or not end[r].is_hole:
            return []
        m, n, g = moves[r][-1], end[r].ref, arcs.group_of[r]
        then = piles(r, n) | {h for h, k in step_of.items() if k > step_of[n]}
        alts = arcs.park[r].get(n, ()) if m.dest.kind == "park" else arcs.hole[g].get((n, m.dest.ref), ())
        pool = pool_of(r)
        for alt in sorted((a for a in alts if a.dest == m.dest and a.origin.heading != m.origin.heading
                           and clear(r, a, then)), key=lambda a: (a.transition.duration_s, a.origin.heading)):
            end[r] = alt.origin
            memo.clear()
            got = options(r, pool)
            if got:
                clock[r] += alt.transition.duration_s - m.transition.duration_s
                moves[r][-1] = alt
                heading[n] = alt.origin.heading
                return got
            end[r] = m.origin
        memo.clear()
        return []

    def score(r: str, o: Option) -> tuple:
        i = o.origin.ref
        cost = o.transition.duration_s + degree_s * degree[i]
        if owner is not None and owner.get(i, r) != r:
            cost += owner_s
        for q in rigs:
            if q != r and end[q].is_hole:
                qx, qy = xy[end[q].ref]
                if math.hypot(qx - xy[i][0], qy - xy[i][1]) < NEAR_LENGTHS * length[r]:
                    cost += near_s
        return (ways_in(r, i, o.origin.heading, piles(r, i)), cost, i, o.origin.heading)

    while left:
        if deadline is not None and time.monotonic() > deadline:
            break
        ready = [r for r in rigs if waiting.get(r, len(left) + 1) > len(left)]
        memo.clear()
        if not ready:  # no rig has a clear motion: the one touching fewest piles, for the coordination to repair
            got = min(((crossed(q, x), q, x) for q in rigs for x in table_options(q, pool_of(q))),
                      key=lambda c: (c[0], score(c[1], c[2])[1:]), default=None)
            if got is None:
                break
            _, r, o = got
            forced.append(o.origin.ref)
        else:
            r = min(ready, key=lambda q: (clock[q], q))
            opts = options(r, pool_of(r)) or turned(r)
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
        step_of[i] = len(step_of)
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
    return Backward(routes, heading, rest, {r: m[::-1] for r, m in moves.items()}, forced)
