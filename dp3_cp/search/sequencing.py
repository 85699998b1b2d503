"""The sequencing sub-problem of the DP3-solver (Mansouri et al. 2016, section 3.1): a total order of the holes.

Sequencing is grown forward: the decision variable is the tail of the order
(the hole without a successor) and its value the hole that follows it. This is
the mirror image of the paper's formulation (a hole without a predecessor,
valued by the hole that precedes it): both decide a total order one
precedence at a time, and growing forward lets the motion sub-problem validate
each new hole from a pose that is already decided. solve-seq: no hole twice.

Grown backward (``Representation.backward``, the paper's own formulation), the variable is the
first hole of the order and its value the hole before it; a move is then checked around the piles
of every hole not yet sequenced (all drilled before it), so the holes sequenced so far are the
undrilled ground a rig backs out into, and no hole can be stranded behind piles: the dead end of
the forward order (a last hole that no rig reaches around everything drilled) does not arise.
The same rankings apply in the mirror image (the hole last in the order is chosen first, near a
park pose; ``drill_last`` holes are sequenced first), without sequence patterns, which are defined
forward.
"""
from __future__ import annotations

import math
from typing import Any, Iterator

import networkx as nx

from .heuristics import rank_heads, rank_successors
from .representation import Representation


class Sequencing:
    """Decision variable: the tail of the order (or the empty order's first place); value: the next hole
    (backward: the head of the order, or its last place; value: the hole before it).

    Values are the unsequenced holes ranked by h_seq^val, restricted to those within ``max_hop``
    times the neighbour distance of the topology (a rig does not tram across the bench between two
    holes of its sequence; pattern and row-switch suggestions are always kept), unless no
    unsequenced hole is left within that distance: then the ``jumps`` nearest come (the holes
    around are done, the order moves on to the nearest group left). With
    ``keep_connected``, a value that would split the unsequenced holes into more groups of the
    neighbour graph than before, cutting off holes within ``fence_zone`` m of the geofence along
    their row, is refused: it strands them (typically the last holes of a row at the fence, when
    a row switch jumps past them), where a rig has no room to come back for them across drilled
    ground, and chronological backtracking would only find that out after trying every order of
    the holes sequenced since. (Holes cut off by the open end stay allowed: rigs reach them
    from outside the pattern.) The ``drill_last`` holes are held back until every other hole is
    sequenced and then end the order, unrestricted by distance, so that the allocation's last run
    ends with them (a drill_last hole inside a run would make its rig wait there for holes it
    drills itself later: an inconsistent STN).
    """

    name = "sequencing"

    def __init__(self, max_hop: float = 2.0, keep_connected: bool = True, fence_zone: float = 30.0,
                 jumps: int = 3):
        self.max_hop = max_hop
        self.keep_connected = keep_connected
        self.fence_zone = fence_zone  #: m along the row from the geofence (the bundled patterns' window)
        self.jumps = jumps  #: holes beyond reach proposed when none is left within it
        self.stranding = 0  #: values refused because they would strand holes (statistics)

    def variables(self, st: Representation) -> list:
        n = len(st.instance.targets)
        if len(st.order) >= n:
            return []
        if st.order and st.growing not in st.heading:
            return []  # the tail's heading comes first (motion), so the next move starts from a known pose
        return [st.growing]

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    def values(self, st: Representation, var: str | None) -> Iterator[str]:
        left = st.unsequenced
        last = set(st.instance.rules.drill_last)
        if st.backward:
            finishing = bool(last & left)  # drill_last holes end the order: sequenced first, from anywhere
            if finishing:
                left &= last
        else:
            if left - last:
                left -= last  # drill_last holes end the order (the rig of the last run drills them last)
            finishing = left <= last  # only drill_last holes left: they may be anywhere on the bench
        if st.row_plan:
            yield from self._planned(st, var, left)
            return
        if var is None:
            rigs = st.instance.rigs
            ends = [(r.park.x, r.park.y) if st.backward else (r.start.x, r.start.y) for r in rigs]
            yield from rank_heads(sorted(left), st.rows, st.open_set, st.pos, ends)
            return
        prev = st.beside(var)
        reach = self.max_hop * float(st.graph.graph.get("threshold", 0.0) or 0.0)
        connected = self.keep_connected and not st.backward  # backward, nothing is left behind piles
        parts = nx.number_connected_components(st.graph.subgraph(left)) if connected and not finishing else 0
        patterns = st.patterns if st.rows.structured and not st.backward else ()  # placed on rows, forward
        # nothing left within reach (the holes around are done): the nearest holes beyond it, a jump
        jumps = self.jumps if reach > 0 and not any(math.dist(st.pos[h], st.pos[var]) <= reach for h in left) else 0
        for h, why in rank_successors(var, prev, left, st.in_order, st.rows, st.pos, patterns, st.fence):
            if not why.startswith("pattern") and not finishing and reach > 0 \
                    and math.dist(st.pos[h], st.pos[var]) > reach:
                if jumps <= 0:
                    continue
                jumps -= 1
            if connected and not finishing and self._strands(st, left - {h}, parts):
                self.stranding += 1
                continue  # h would cut holes by the fence off from the rest
            yield h

    @staticmethod
    def describe(st: Representation, var: str | None) -> str:
        """The dead end of ``var`` in words (for the diagnosis)."""
        if var is None:
            return f"no {'last' if st.backward else 'first'} hole of the order leads to a plan"
        return (f"no unsequenced hole can {'precede' if st.backward else 'follow'} {var} "
                f"({len(st.order)}/{len(st.instance.targets)} sequenced)")

    def _strands(self, st: Representation, rest: set[str], parts: int) -> bool:
        """Whether ``rest`` (the unsequenced holes after a value) splits into more groups than
        ``parts`` with a group cut off (not the largest) holding a hole within ``fence_zone`` m
        of the geofence along its row."""
        comps = list(nx.connected_components(st.graph.subgraph(rest)))
        if len(comps) <= parts:
            return False

        def room(x: str) -> float:
            return min(st.fence.to_start[x], st.fence.to_end[x])

        comps.sort(key=lambda c: (len(c), max(room(x) for x in c)))  # the rest: largest, then roomiest
        return any(room(x) <= self.fence_zone for comp in comps[:-1] for x in comp)

    @staticmethod
    def _planned(st: Representation, var: str | None, left: set[str]) -> Iterator[str]:
        """An operator's row plan as the sequencing heuristic: along the current row, then an end
        of the next planned row (the nearest first)."""
        assert st.row_plan is not None
        plan = [(rig, k) for rig in (r.id for r in st.instance.rigs) for k in st.row_plan.get(rig, ())]
        row_of, pos_of = st.rows.row_of(), st.rows.position_of()
        if var is not None:
            k = row_of[var]
            row = st.rows.rows[k]
            i = pos_of[var]
            for j in (i - 1, i + 1):
                if 0 <= j < len(row) and row[j] in left:
                    yield row[j]
            if any(h in left for h in row):
                return
        nxt = next(((rig, k) for rig, k in plan if any(h in left for h in st.rows.rows[k])), None)
        if nxt is None:
            return
        rig, k = nxt
        row = [h for h in st.rows.rows[k] if h in left]
        ref = st.pos[var] if var is not None else (st.instance.rig(rig).start.x, st.instance.rig(rig).start.y)
        for h in sorted({row[0], row[-1]}, key=lambda h: math.dist(st.pos[h], ref)):
            yield h

    def apply(self, st: Representation, var: str | None, value: str) -> Any | None:
        if value in st.in_order:  # solve-seq: the order stays total (no hole twice)
            return None
        if st.backward:
            st.order.insert(0, value)
        else:
            st.order.append(value)
        return value

    def undo(self, st: Representation, token: Any) -> None:
        assert st.order and st.growing == token
        st.order.pop(0 if st.backward else -1)
