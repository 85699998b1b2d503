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
"""
from __future__ import annotations

import itertools
import math
import time
from typing import Any, Callable, Iterable, Iterator

from ..motion.api import Endpoint
from .engine import Timeout
from .heuristics import rank_headings
from .representation import Representation


class Motion:
    """Decision variable: the last hole of the order while it has no heading; values: grid headings,
    validated by the oracle from the predecessor's pose around the piles of all preceding holes
    (the first hole from the start pose of the rig nearest to it)."""

    name = "motion"

    def __init__(self, successors: Callable[[Representation, str], Iterable[str]] | None = None,
                 tight_m: float | None = None, exit_candidates: int = 2, exit_headings: int = 2):
        self.successors = successors  #: the sequencing heuristic's next holes (None: no exit check)
        self.tight_m = tight_m  #: m from the geofence (None: the reference rig's length + 4 m)
        self.exit_candidates = exit_candidates
        self.exit_headings = exit_headings
        self.exit_refused = 0  #: headings refused by the exit check (statistics)
        self._fence_m: dict[str, float] = {}
        self._exit_refused_at: dict[tuple[str, int], int] = {}  #: (hole, place in the order) -> refusals

    def variables(self, st: Representation) -> list:
        if st.order and st.order[-1] not in st.heading:
            return [st.order[-1]]
        return []

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    def values(self, st: Representation, var: str) -> Iterator[int]:
        inst = st.instance
        grid = inst.settings.heading_grid_deg()
        allowed = [k for k, h in enumerate(grid) if h in inst.allowed_headings_deg(var)]
        if len(st.order) > 1:
            prev = st.order[-2]
            origin_heading: int | None = st.heading[prev]
            ox, oy = st.pos[prev]
        else:
            rig_id, _ = self.origin(st, var)
            start = st.instance.rig(rig_id).start
            step = 360.0 / len(grid)
            origin_heading = int(round((start.heading_deg - inst.settings.heading_offset_deg) / step)) % len(grid)
            ox, oy = start.x, start.y
        hx, hy = st.pos[var]
        travel = math.atan2(hy - oy, hx - ox)
        yield from rank_headings(var, allowed, st.rows, st.order, st.heading, origin_heading, len(grid), travel,
                                 math.radians(inst.settings.heading_offset_deg), back=self.back(st, var))

    @staticmethod
    def back(st: Representation, hole: str) -> float | None:
        """The direction (rad) the rig should face on ``hole`` (see :func:`rank_headings`): towards
        its predecessor when that is its row neighbour; out of its row (from its undrilled row
        neighbour through it) when it starts a row; with no row structure, away from the
        mean of its undrilled neighbours in the topology. None when nothing tells, and for the
        first hole of the order (reached from a start pose: the start heading leads there, and
        on tiny4 facing out of the row from the start left only an uneven allocation)."""
        x, y = st.pos[hole]
        i = st.order.index(hole)
        if i == 0:
            return None
        prev = st.order[i - 1]
        done = set(st.order[:i])
        if st.rows.structured:
            nbrs = st.rows.neighbours_in_row(hole)
            if prev is not None and prev in nbrs:
                return math.atan2(st.pos[prev][1] - y, st.pos[prev][0] - x)
            todo = [h for h in nbrs if h not in done]
            if len(todo) == 1:
                return math.atan2(y - st.pos[todo[0]][1], x - st.pos[todo[0]][0])
            return None
        todo = [h for h in st.graph.neighbors(hole) if h not in done]
        if not todo:
            return None
        mx, my = (sum(st.pos[h][k] for h in todo) / len(todo) for k in (0, 1))
        if math.hypot(x - mx, y - my) < 1e-6:
            return None
        return math.atan2(y - my, x - mx)

    def describe(self, st: Representation, var: str) -> str:
        """The dead end of ``var`` in words (for the diagnosis)."""
        _, origin = self.origin(st, var)
        where = f"rig start {origin.ref}" if not origin.is_hole else \
            f"{origin.ref} (heading {st.instance.settings.heading_grid_deg()[origin.heading]:g} deg)"
        n = len(st.instance.allowed_headings_deg(var))
        exits = self._exit_refused_at.get((var, len(st.order)), 0)
        return (f"no allowed heading of {var} ({n}) is reachable from {where} around the piles of "
                f"{len(st.order) - 1} drilled holes"
                + (f" and leaves it again ({exits} refused by the exit check)" if exits else ""))

    def origin(self, st: Representation, hole: str) -> tuple[str, Endpoint]:
        i = st.order.index(hole)
        if i == 0:
            t = st.pos[hole]
            rig = min(st.instance.rigs, key=lambda r: math.dist((r.start.x, r.start.y), t))
            if rig.model != st.instance.rig(st.reference_rig).model:
                rig = st.instance.rig(st.reference_rig)
            return rig.id, Endpoint.start(rig.id)
        prev = st.order[i - 1]
        return st.reference_rig, Endpoint.hole(prev, st.heading[prev])

    def apply(self, st: Representation, var: str, value: int) -> Any | None:
        rig, origin = self.origin(st, var)
        piles = frozenset(st.order[:-1])
        tr = st.oracle.transition(rig, origin, Endpoint.hole(var, value), piles)
        if tr is None:
            return None
        if not self._can_leave(st, var, value):
            self.exit_refused += 1
            key = (var, len(st.order))
            self._exit_refused_at[key] = self._exit_refused_at.get(key, 0) + 1
            return None
        st.heading[var] = value
        st.link[var] = tr
        return var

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
        del st.heading[token]
        del st.link[token]
