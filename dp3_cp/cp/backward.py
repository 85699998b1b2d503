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
turn (a one-step look-ahead; a hole only the rig's start leg reaches would end its route, so it
comes after those), then the cheapest by: the motion's duration, ``DEGREE_S`` per neighbour
still left (Warnsdorff's rule: the holes with few ways left go first, so that none is left
behind), ``NEAR_S`` when it lies within ``NEAR_LENGTHS`` rig lengths of another rig's current
hole (the rigs keep apart), ``OWNER_S`` when an allocation given (the routing's) has it with
another rig. Drill-last holes are taken first (after them every other hole is a pile).

A rig with no clear motion into its current hole turns there (that hole at another heading, if
its motion out still clears the piles of then and some clear motion leads into it), else waits
until another has taken a hole (fewer piles); where the tables hold no clear motion at all, the
nearest holes are asked of the oracle around the piles (``asks`` queries in all). When no rig has
a clear motion, the table motion over the fewest piles is taken (``forced``: the coordination's
order repairs mend those routes); holes no rig could take at all are returned first in the route
of the rig whose first hole is nearest (few piles exist when they are drilled).

Written by hand: a list scheduling run backwards, whose feasibility test (the piles at each step
depend on the construction itself) no library in the stack provides.

Units: seconds, metres.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..instance import Instance
from ..motion.api import Endpoint
from .arcs import Option
from .headings import Quota, Steps, facing_away, nearest_holes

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
    b = _Build(instance, steps, asks, deadline, degree_s, near_s, owner, owner_s)
    b.run()
    return b.result()


class _Build:
    """The state of one construction: the holes left, each rig's current endpoint (where its route,
    built so far backwards, begins) and backward clock, the motions taken."""

    def __init__(self, instance: Instance, steps: Steps, asks: int, deadline: float | None, degree_s: float,
                 near_s: float, owner: dict[str, str] | None, owner_s: float):
        self.instance, self.steps, self.arcs = instance, steps, steps.arcs
        self.quota = Quota(asks, deadline)
        self.degree_s, self.near_s, self.owner, self.owner_s = degree_s, near_s, owner, owner_s
        self.rigs = [r.id for r in instance.rigs]
        self.xy = {t.id: (t.x, t.y) for t in instance.targets}
        self.lasts = set(instance.rules.drill_last)
        self.left = set(self.xy)
        #: rig group -> hole -> the holes the tables hold a motion from
        self.into: dict[str, dict[str, list[str]]] = {g: {} for g in self.arcs.hole}
        for g, table in self.arcs.hole.items():
            for i, j in table:
                self.into[g].setdefault(j, []).append(i)
        self.near_of: dict[str, set[str]] = {h: set() for h in self.xy}  # holes with a motion into it
        for g in self.into:
            for j, srcs in self.into[g].items():
                self.near_of[j].update(srcs)
        self.degree = {h: len(self.near_of[h]) for h in self.xy}  #: neighbours still left
        self.length = {r.id: instance.models[r.model].length for r in instance.rigs}
        self.end = {r: Endpoint.park(r) for r in self.rigs}
        self.clock = {r: 0.0 for r in self.rigs}
        self.moves: dict[str, list[Option]] = {r: [] for r in self.rigs}  #: backwards: the last first
        self.heading: dict[str, int] = {}
        self.pile_until: dict[str, tuple[str, float]] = {}  #: hole -> (rig, backward time its pile exists until)
        self.waiting: dict[str, int] = {}  #: rig -> holes left when it found nothing (tries again when fewer)
        self.forced: list[str] = []  #: holes taken by a motion over piles (no rig had a clear one)
        self.step_of: dict[str, int] = {}  #: hole -> when it was taken (0 first)
        self.memo: dict[tuple[str, str], frozenset[str]] = {}  #: (rig, hole) -> its piles, for one step

    def run(self) -> None:
        """Take holes until none is left, no rig can take one, or the deadline."""
        while self.left and not self.quota.past():
            ready = [r for r in self.rigs if self.waiting.get(r, len(self.left) + 1) > len(self.left)]
            self.memo.clear()
            if ready:
                r = min(ready, key=lambda q: (self.clock[q], q))
                opts = self.options(r, self.pool_of(r)) or self.turned(r)
                if not opts:  # nothing clear now: this rig waits until another has taken a hole
                    self.waiting[r] = len(self.left)
                    others = [self.clock[q] for q in ready if q != r]
                    if others:
                        self.clock[r] = max(self.clock[r], min(others))
                    continue
                self.take(r, min(opts, key=lambda x: self.score(r, x)))
                continue
            # no rig has a clear motion: the one touching fewest piles, for the coordination to repair
            got = min(((self.crossed(q, x), q, x) for q in self.rigs for x in self.table_options(q, self.pool_of(q))),
                      key=lambda c: (c[0], self.score(c[1], c[2])[1:]), default=None)
            if got is None:
                break
            self.forced.append(got[2].origin.ref)
            self.take(got[1], got[2])

    def take(self, r: str, o: Option) -> None:
        """Rig ``r`` takes the hole ``o`` leaves (the motion ``o`` into its current endpoint)."""
        i = o.origin.ref
        t_move = self.clock[r] + o.transition.duration_s
        self.clock[r] = t_move + self.instance.dwell_time(i, self.instance.models[self.instance.rig(r).model])
        self.pile_until[i] = (r, t_move)
        self.left.discard(i)
        for k in self.near_of[i]:
            if i in self.near_of[k]:
                self.degree[k] -= 1
        self.moves[r].append(o)
        self.step_of[i] = len(self.step_of)
        self.heading[i] = o.origin.heading
        self.end[r] = o.origin
        self.waiting.clear()

    def result(self) -> Backward:
        routes = {r: [m.origin.ref for m in reversed(self.moves[r])] for r in self.rigs}
        rest = sorted(self.left)
        for h in rest:  # holes no rig took: first in the route whose first hole is nearest
            allowed = [r for r in self.rigs if self.instance.may_drill(r, h)]
            if allowed:
                routes[min(allowed, key=lambda r: (self._first_distance(routes[r], r, h), r))].insert(0, h)
        return Backward(routes, self.heading, rest, {r: m[::-1] for r, m in self.moves.items()}, self.forced)

    def _first_distance(self, route: list[str], r: str, h: str) -> float:
        """Distance (m) from hole ``h`` to the first hole of ``route`` (none: rig ``r``'s start)."""
        p = self.xy[route[0]] if route else (self.instance.rig(r).start.x, self.instance.rig(r).start.y)
        return math.hypot(p[0] - self.xy[h][0], p[1] - self.xy[h][1])

    def piles(self, r: str, i: str) -> frozenset[str]:
        """The piles that exist while rig ``r`` leaves hole ``i`` backwards at its clock: the holes left
        (drilled before), the other rigs' holes their clocks drill before, every other hole out of a
        drill-last hole."""
        if (r, i) not in self.memo:
            out = set(self.left)
            out.update(h for h, (q, until) in self.pile_until.items() if q != r and until > self.clock[r])
            if i in self.lasts:
                out.update(h for h in self.xy if h not in self.lasts)
            out.discard(i)
            self.memo[(r, i)] = frozenset(out)
        return self.memo[(r, i)]

    def _dwell(self, r: str, o: Option) -> frozenset[str]:
        """The holes whose piles rig ``r``'s footprint covers while drilling the hole ``o`` leaves."""
        return self.arcs.dwell_touches[self.arcs.group_of[r]].get((o.origin.ref, o.origin.heading), frozenset())

    def clear(self, r: str, o: Option, pl: frozenset[str]) -> bool:
        return not (o.touches & pl) and not (self._dwell(r, o) & pl)

    def crossed(self, r: str, o: Option) -> int:
        """How many piles a motion of rig ``r`` and its footprint while drilling touch."""
        pl = self.piles(r, o.origin.ref)
        return len(o.touches & pl) + len(self._dwell(r, o) & pl)

    def ways_in(self, r: str, i: str, a: int, pl: frozenset[str]) -> int:
        """How (``i``, ``a``) can be reached: 0 by a table motion out of a hole left around the
        others' piles, 1 only by the rig's start leg (``i`` would be its first hole), 2 not at all."""
        dest = Endpoint.hole(i, a)
        g = self.arcs.group_of[r]
        for k in self.into[g].get(i, ()):  # (a hole's options and footprint never touch its own pile)
            if k in self.left and k != i and self.instance.may_drill(r, k):
                if any(o.dest == dest and self.clear(r, o, pl) for o in self.arcs.hole[g].get((k, i), ())):
                    return 0
        return 1 if any(o.dest == dest for o in self.arcs.start[r].get(i, ())) else 2

    def pool_of(self, r: str) -> set[str]:
        """The holes rig ``r`` may take next: those left it may drill, the drill-last ones first."""
        pool = {h for h in self.left if self.instance.may_drill(r, h)}
        return pool & self.lasts if self.left & self.lasts else pool

    def table_options(self, r: str, pool: set[str]) -> list[Option]:
        """The table motions of rig ``r`` into its current endpoint out of a hole of ``pool``."""
        e, g = self.end[r], self.arcs.group_of[r]
        if e.is_hole:
            src = [self.arcs.hole[g].get((i, e.ref), ()) for i in self.into[g].get(e.ref, ()) if i in pool]
        else:
            src = [opts for i, opts in self.arcs.park[r].items() if i in pool]
        return [o for opts in src for o in opts if o.dest == e]

    def options(self, r: str, pool: set[str]) -> list[Option]:
        """The clear motions of rig ``r`` into its current endpoint out of a hole of ``pool``; where
        the tables hold none, the oracle's around the piles out of the nearest holes of ``pool``."""
        e = self.end[r]
        out = [o for o in self.table_options(r, pool) if self.clear(r, o, self.piles(r, o.origin.ref))]
        if out or self.quota.late():
            return out
        to = self.xy[e.ref] if e.is_hole else (self.instance.rig(r).park.x, self.instance.rig(r).park.y)
        for i in nearest_holes(self.instance, pool, to, NEAREST):
            pl = self.piles(r, i)
            for a in facing_away(self.instance, self.arcs, i, to)[:ASK_HEADINGS]:
                o = Endpoint.hole(i, a)
                if self.quota.late() and not self.steps.known(r, o, e, pl):
                    return out
                got = self.steps.ask_within(self.quota, r, o, e, pl)
                if got is not None and self.clear(r, got, pl):
                    out.append(got)
        return out

    def turned(self, r: str) -> list[Option]:
        """When nothing clear leads into rig ``r``'s current hole: its last hole taken at another
        heading whose motion out and footprint clear the piles of then (the holes taken since by the
        other rigs included), if some clear motion leads into that one; its options (the rig turned)."""
        if not self.moves[r] or not self.end[r].is_hole:
            return []
        m, n, g = self.moves[r][-1], self.end[r].ref, self.arcs.group_of[r]
        then = self.piles(r, n) | {h for h, k in self.step_of.items() if k > self.step_of[n]}
        alts = self.arcs.park[r].get(n, ()) if m.dest.kind == "park" else self.arcs.hole[g].get((n, m.dest.ref), ())
        pool = self.pool_of(r)
        for alt in sorted((a for a in alts if a.dest == m.dest and a.origin.heading != m.origin.heading
                           and self.clear(r, a, then)), key=lambda a: (a.transition.duration_s, a.origin.heading)):
            self.end[r] = alt.origin
            self.memo.clear()
            got = self.options(r, pool)
            if got:
                shift = alt.transition.duration_s - m.transition.duration_s
                self.clock[r] += shift
                self.pile_until[n] = (r, self.pile_until[n][1] + shift)
                self.moves[r][-1] = alt
                self.heading[n] = alt.origin.heading
                return got
            self.end[r] = m.origin
        self.memo.clear()
        return []

    def score(self, r: str, o: Option) -> tuple:
        """The order of rig ``r``'s candidate motions: how the hole can be reached, then its cost (s)."""
        i, xy = o.origin.ref, self.xy
        cost = o.transition.duration_s + self.degree_s * self.degree[i]
        if self.owner is not None and self.owner.get(i, r) != r:
            cost += self.owner_s
        for q in self.rigs:
            if q != r and self.end[q].is_hole:
                qx, qy = xy[self.end[q].ref]
                if math.hypot(qx - xy[i][0], qy - xy[i][1]) < NEAR_LENGTHS * self.length[r]:
                    cost += self.near_s
        return (self.ways_in(r, i, o.origin.heading, self.piles(r, i)), cost, i, o.origin.heading)
