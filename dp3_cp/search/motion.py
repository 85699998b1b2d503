"""The motion-planning sub-problem of the DP3-solver (Mansouri et al. 2016, section 3.2): approach headings.

A decision variable is the last hole of the order while it has no heading; its
values are the allowed grid headings (``rules.headings``), ranked by h_mp^val;
solve-mp asks the motion oracle for a motion from the predecessor's pose that
keeps clear of the piles of every preceding hole.

Exit check (forward checking, optional, off in :func:`dp3_cp.search.solve_search`): with
``successors`` given, a heading on a hole within ``tight_m`` of the geofence is accepted only
if the rig can also leave the hole that way, towards one of the ``exit_candidates`` holes the
sequencing heuristic would propose next, with one of ``exit_headings`` headings (the same
heading first, then its opposite). Measured on bench27 (240 s, load average 19): with the
check no plan (93 headings refused, 1145 failed oracle queries), without it a verified plan
in 191 s; so it stays off.

Breaks (several rigs). The total order is one chain of moves of the reference rig, but the
allocation cuts it into runs, one per rig, and the move across a cut is never driven. So when no
heading of the new hole has a move from (forward) or to (backward) the hole beside it, the headings
are tried again as :class:`Break` values: the order is cut there (the hole after the cut reached
from a start pose, backward also the hole before it leaving to a park pose), at most one fewer
times than there are rigs, and the allocation only proposes splits with a cut at every break.

Dead states (nogoods). What can still follow a heading decision depends only on the holes in the
order (the piles, or backward the undrilled ground), the hole the order grows from and its heading:
the rankings use the history only to order the values. So when the search backtracks out of such a
decision and nothing below it completed the order (allocation was never asked), the state (with the
number of breaks used) is dead and is refused at once wherever the search meets it again (a different order of the same holes
ending on the same pose): chronological backtracking otherwise re-explores the same dead end once for
every order of the holes sequenced before it.

With the order grown backward (:mod:`.sequencing`), the variable is the first hole of the order and
the motion checked is the one from it to its successor (whose heading is decided), around the piles
of every hole not yet sequenced; the last hole of the order is checked by a motion to the park pose
of the rig parking nearest to it, around every other pile. The headings are ranked the same way,
on the order read from its end.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator

from ..motion.api import Endpoint
from .engine import Timeout
from .heuristics import rank_headings
from .representation import Representation


@dataclass(frozen=True)
class Break:
    """A motion value: ``heading`` for the hole, the order cut between it and the hole beside it
    (a run ends there and another begins: see :meth:`Motion._break_ok`)."""

    heading: int


class Motion:
    """Decision variable: the hole the order grows from (its last, or backward its first) while it
    has no heading; values: grid headings, validated by the oracle from the predecessor's pose
    around the piles of all preceding holes (the first hole from the start pose of the rig nearest
    to it; backward, see the module docstring), then the same headings as breaks."""

    name = "motion"

    def __init__(self, successors: Callable[[Representation, str], Iterable[str]] | None = None,
                 tight_m: float | None = None, exit_candidates: int = 2, exit_headings: int = 2,
                 max_dead: int = 200_000, breaks: bool = True):
        self.successors = successors  #: the sequencing heuristic's next holes (None: no exit check)
        self.tight_m = tight_m  #: m from the geofence (None: the reference rig's length + 4 m)
        self.exit_candidates = exit_candidates
        self.exit_headings = exit_headings
        self.exit_refused = 0  #: headings refused by the exit check (statistics)
        self._fence_m: dict[str, float] = {}
        #: (holes in the order, the hole it grows from, its heading value, breaks used) whose subtree
        #: never completed the order
        self.dead: set[tuple[frozenset[str], str, "int | Break", int]] = set()
        self.max_dead = max_dead
        self.breaks = breaks  #: cut the order where no move is found (several rigs)
        self.dead_hits = 0  #: values refused as dead states (statistics)
        self._exit_refused_at: dict[tuple[str, int], int] = {}  #: (hole, place in the order) -> refusals

    def variables(self, st: Representation) -> list:
        if st.order and st.growing not in st.heading:
            return [st.growing]
        return []

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    def values(self, st: Representation, var: str) -> Iterator[int]:
        inst = st.instance
        grid = inst.settings.heading_grid_deg()
        allowed = [k for k, h in enumerate(grid) if h in inst.allowed_headings_deg(var)]
        other = st.beside(var)
        if other is not None:
            origin_heading: int | None = st.heading[other]
            ox, oy = st.pos[other]
        else:
            rig_id, _ = self.origin(st, var)
            rig = st.instance.rig(rig_id)
            end = rig.park if st.backward else rig.start
            step = 360.0 / len(grid)
            origin_heading = int(round((end.heading_deg - inst.settings.heading_offset_deg) / step)) % len(grid)
            ox, oy = end.x, end.y
        hx, hy = st.pos[var]
        travel = math.atan2(hy - oy, hx - ox)
        order = st.order[::-1] if st.backward else st.order  # the hole decided last at the end
        ranked = rank_headings(var, allowed, st.rows, order, st.heading, origin_heading, len(grid), travel,
                               math.radians(inst.settings.heading_offset_deg), back=self.back(st, var))
        yield from ranked
        if other is not None and self.breaks and not st.row_plan and len(st.breaks) < len(inst.rigs) - 1:
            yield from (Break(k) for k in ranked)

    @staticmethod
    def back(st: Representation, hole: str) -> float | None:
        """The direction (rad) the rig should face on ``hole`` (see :func:`rank_headings`): towards
        the drilled ground, so that it backs out of the hole into undrilled ground. Forward: towards
        its predecessor when that is its row neighbour; out of its row (from its undrilled row
        neighbour through it) when it starts a row; with no row structure, away from the mean of
        its undrilled neighbours in the topology. Backward (the successor decided, the holes not
        yet sequenced all drilled before): away from its successor when that is its row neighbour;
        towards its one unsequenced row neighbour; with no row structure, towards the mean of its
        unsequenced neighbours. None when nothing tells, and for the first hole of a forward order
        (reached from a start pose: the start heading leads there, and on tiny4 facing out of the
        row from the start left only an uneven allocation)."""
        x, y = st.pos[hole]
        other = st.beside(hole)
        if other is None and not st.backward:
            return None

        def towards(pts: list[tuple[float, float]], sign: float) -> float | None:
            mx, my = (sum(p[k] for p in pts) / len(pts) for k in (0, 1))
            if math.hypot(x - mx, y - my) < 1e-6:
                return None
            return math.atan2(sign * (my - y), sign * (mx - x))

        i = st.order.index(hole)
        done = set(st.order[:i]) if not st.backward else st.unsequenced
        if st.rows.structured:
            nbrs = st.rows.neighbours_in_row(hole)
            if other is not None and other in nbrs:
                return towards([st.pos[other]], -1.0 if st.backward else 1.0)
            if st.backward:
                drilled = [h for h in nbrs if h in done]
                return towards([st.pos[drilled[0]]], 1.0) if len(drilled) == 1 else None
            todo = [h for h in nbrs if h not in done]
            return towards([st.pos[todo[0]]], -1.0) if len(todo) == 1 else None
        if st.backward:
            drilled = [st.pos[h] for h in st.graph.neighbors(hole) if h in done]
            return towards(drilled, 1.0) if drilled else None
        todo = [st.pos[h] for h in st.graph.neighbors(hole) if h not in done]
        return towards(todo, -1.0) if todo else None

    def describe(self, st: Representation, var: str) -> str:
        """The dead end of ``var`` in words (for the diagnosis)."""
        grid = st.instance.settings.heading_grid_deg()
        _, origin = self.origin(st, var)
        n = len(st.instance.allowed_headings_deg(var))
        if st.backward:
            _, _, dest, piles, _ = self._leg(st, var, 0)
            where = f"the park pose of {dest.ref}" if not dest.is_hole else \
                f"{dest.ref} (heading {grid[dest.heading]:g} deg)"
            return (f"no allowed heading of {var} ({n}) leads to {where} around the piles of "
                    f"{len(piles)} holes drilled before it")
        where = f"rig start {origin.ref}" if not origin.is_hole else \
            f"{origin.ref} (heading {grid[origin.heading]:g} deg)"
        exits = self._exit_refused_at.get((var, len(st.order)), 0)
        return (f"no allowed heading of {var} ({n}) is reachable from {where} around the piles of "
                f"{len(st.order) - 1} drilled holes"
                + (f" and leaves it again ({exits} refused by the exit check)" if exits else ""))

    def origin(self, st: Representation, hole: str) -> tuple[str, Endpoint]:
        """The rig whose motion validates ``hole``'s heading and the decided end of that motion: the
        predecessor's pose (forward) or the successor's (backward); for the end of the order, the
        start (forward) or park pose (backward) of the rig nearest to it (the reference rig when
        that one is of another model)."""
        other = st.beside(hole)
        if other is None:
            rig = self.nearest_rig(st, hole, park=st.backward)
            return rig, (Endpoint.park(rig) if st.backward else Endpoint.start(rig))
        return st.reference_rig, Endpoint.hole(other, st.heading[other])

    @staticmethod
    def nearest_rig(st: Representation, hole: str, park: bool) -> str:
        """The rig whose start (or park) pose is nearest to ``hole``; the reference rig when that one
        is of another model."""
        t = st.pos[hole]
        end = (lambda r: r.park) if park else (lambda r: r.start)
        rig = min(st.instance.rigs, key=lambda r: math.dist((end(r).x, end(r).y), t))
        return rig.id if rig.model == st.instance.rig(st.reference_rig).model else st.reference_rig

    def _leg(self, st: Representation, var: str, value: int
             ) -> tuple[str, Endpoint, Endpoint, frozenset[str], str | None]:
        """The motion that validates heading ``value`` of ``var``: rig, origin, destination, the
        piles around it, and the hole whose ``link`` it is (None: a park leg, kept nowhere)."""
        rig, decided = self.origin(st, var)
        here = Endpoint.hole(var, value)
        if not st.backward:
            return rig, decided, here, frozenset(st.order[:-1]), var
        return rig, here, decided, frozenset(st.unsequenced), decided.ref if decided.is_hole else None

    def _break_ok(self, st: Representation, var: str, k: int) -> str | None:
        """Whether the order may be cut between ``var`` (heading ``k``) and the hole beside it: the
        hole after the cut is reached from the start pose of the rig starting nearest to it (no
        piles: that rig drives in while the others work; around every other pile for a drill_last
        hole, which its rig reaches only once every other hole is drilled) and, backward, the hole
        before it reaches the park pose of the rig parking nearest to it (around the piles drilled
        before it). The hole that begins the new run, or None."""
        other = st.beside(var)
        before, after = (var, other) if st.backward else (other, var)
        k_before, k_after = (k, st.heading[other]) if st.backward else (st.heading[other], k)
        rig_in = self.nearest_rig(st, after, park=False)
        # a drill_last hole is drilled after every other hole: its rig drives in around all their piles
        around = frozenset(t.id for t in st.instance.targets) - {after} \
            if after in st.instance.rules.drill_last else frozenset()
        if st.oracle.transition(rig_in, Endpoint.start(rig_in), Endpoint.hole(after, k_after), around) is None:
            return None
        if st.backward:  # forward, allocation checks the park leg of the run that ends here
            rig_out = self.nearest_rig(st, before, park=True)
            piles = frozenset(st.unsequenced)
            if st.oracle.transition(rig_out, Endpoint.hole(before, k_before), Endpoint.park(rig_out),
                                    piles) is None:
                return None
        return after

    def apply(self, st: Representation, var: str, value: "int | Break") -> Any | None:
        state = (frozenset(st.order), var, value, len(st.breaks))
        if state in self.dead:
            self.dead_hits += 1
            return None
        if isinstance(value, Break):
            cut = self._break_ok(st, var, value.heading)
            if cut is None:
                return None
            st.heading[var] = value.heading
            st.breaks.add(cut)
            return var, None, state, st.complete_orders, cut
        rig, origin, dest, piles, key = self._leg(st, var, value)
        tr = st.oracle.transition(rig, origin, dest, piles)
        if tr is None:
            return None
        if not st.backward and not self._can_leave(st, var, value):
            self.exit_refused += 1
            at = (var, len(st.order))
            self._exit_refused_at[at] = self._exit_refused_at.get(at, 0) + 1
            return None
        st.heading[var] = value
        if key is not None:
            st.link[key] = tr
        return var, key, state, st.complete_orders, None

    def _tight(self, st: Representation, hole: str) -> bool:
        if not self._fence_m:
            import shapely

            boundary = st.instance.geofence_polygon().exterior
            self._fence_m = {h: float(boundary.distance(shapely.Point(*p))) for h, p in st.pos.items()}
        limit = self.tight_m if self.tight_m is not None else st.instance.model_of(st.reference_rig).length + 4.0
        return self._fence_m[hole] < limit

    def _can_leave(self, st: Representation, hole: str, k: int) -> bool:
        """The exit check (module docstring): True when ``hole`` is not tight, is the last hole,
        or a motion leaves it with heading ``k`` to one of the next holes."""
        if self.successors is None or len(st.order) >= len(st.instance.targets) or not self._tight(st, hole):
            return True
        grid = st.instance.settings.heading_grid_deg()
        n = len(grid)
        piles = frozenset(st.order)
        tried = False
        for nxt in itertools.islice(self.successors(st, hole), self.exit_candidates):
            allowed = [j for j, h in enumerate(grid) if h in st.instance.allowed_headings_deg(nxt)]
            ranked = sorted(allowed, key=lambda j: (min((j - k) % n, (k - j) % n) not in (0, n // 2),
                                                    j != k, j))
            for j in ranked[:self.exit_headings]:
                if time.monotonic() > st.deadline:
                    raise Timeout()
                tried = True
                if st.oracle.transition(st.reference_rig, Endpoint.hole(hole, k), Endpoint.hole(nxt, j),
                                        piles) is not None:
                    return True
        return not tried

    def undo(self, st: Representation, token: Any) -> None:
        hole, key, state, complete, cut = token
        if st.complete_orders == complete and len(self.dead) < self.max_dead:
            self.dead.add(state)  # nothing below it reached a complete order: a dead state
        del st.heading[hole]
        if cut is not None:
            st.breaks.discard(cut)
        if key is not None:
            del st.link[key]
