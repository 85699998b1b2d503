"""The coordination sub-problem of the DP3-solver (Mansouri et al. 2016, section 3.5).

Decision variables are pairs of occupancies of different rigs that overlap in
space and, at the earliest times of the STN, in time, and occupancies that
touch a pile before it exists; values are orderings (one before the other;
a pile can only come after), validated by the STN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterator, Sequence

import shapely

from ..stn import STN, InconsistentError
from .engine import Backjump
from .representation import OVERLAP_TOL_S, PILE_MARGIN_S, Occupancy, Representation, TimeRef


@dataclass(frozen=True)
class Conflict:
    """Two occupancies of different rigs that overlap in space and, at the earliest times, in time;
    or an occupancy that touches a pile (``second`` is then the pile's drill end)."""

    first: Occupancy
    second: Occupancy | None
    pile: str | None
    overlap_s: float  #: when the overlap begins (s)


class Coordination:
    """Decision variables: conflicts (see :class:`Conflict`); values: one before the other
    (a pile can only come after); solver: the STN. Variable order: the most constrained first
    (pile conflicts, then the earliest overlap); value order by temporal flexibility: the
    ordering that leaves the earlier TTC first. A conflict that no ordering can resolve even
    without coordination decisions, or that reaches a dead end ``max_dead_ends`` times under one
    allocation, makes the search jump back past the coordination and temporal decisions."""

    name = "coordination"

    def __init__(self, max_dead_ends: int = 4):
        self.max_dead_ends = max_dead_ends

    @staticmethod
    def describe(st: Representation, var: Conflict) -> str:
        """The dead end in words (for the diagnosis)."""
        return f"no ordering resolves: {_describe(var)}"

    def variables(self, st: Representation) -> list:
        inst = st.instance
        if st.allocation is None or any(r.id not in st.points for r in inst.rigs):
            return []
        if st.pairs is None:
            st.pairs = _spatial_pairs(st)
        if st.base_stn is None:
            st.base_stn = st.stn.copy()
        est = st.stn.earliest
        out: list[Conflict] = []

        def t(ref: TimeRef | None) -> float:
            return math.inf if ref is None else est(ref.p) + ref.offset

        for a, b in st.pairs:
            a0, a1, b0, b1 = t(a.start), t(a.end), t(b.start), t(b.end)
            if a0 < b1 - OVERLAP_TOL_S and b0 < a1 - OVERLAP_TOL_S:
                out.append(Conflict(a, b, None, max(a0, b0)))
        drill_end = {v["hole"]: (r, v["DE"]) for r, p in st.points.items() for v in p["visits"]}
        for rig, occs in st.occupancies.items():
            for o in occs:
                for h in o.touches:
                    if h not in drill_end:
                        continue
                    de = est(drill_end[h][1])
                    if t(o.end) > de - PILE_MARGIN_S + OVERLAP_TOL_S:
                        out.append(Conflict(o, None, h, max(t(o.start), de)))
        return out

    def choose(self, st: Representation, variables: list) -> Any:
        # the most constrained first: pile conflicts (one possible ordering), then the earliest overlap
        return min(variables, key=lambda c: (c.pile is None, c.overlap_s, c.first.label))

    def values(self, st: Representation, var: Conflict) -> Iterator[tuple]:
        if var.pile is not None:
            options = [("before-pile", var.first, var.pile)]
        else:
            options = [("before", var.first, var.second), ("before", var.second, var.first)]
            options = [o for o in options if o[1].end is not None]
        scored = []
        for o in options:
            c = _post(st, o)
            if c is None:
                continue
            scored.append((st.ttc(), len(scored), o))
            st.stn.remove_constraint(c)
        if not scored:
            what = _describe(var)
            st.coord_failures[what] = st.coord_failures.get(what, 0) + 1
            if st.base_stn is not None and not _feasible_forced(st, options):
                # no ordering fits even with only the coordination decisions that had no alternative
                # (a move touching a pile before it appears): only an earlier choice of sequence,
                # heading or allocation can remove this conflict
                raise Backjump({"coordination", "temporal"}, f"unresolvable: {what}")
            if st.coord_failures[what] >= self.max_dead_ends:
                # the same conflict keeps failing whatever was decided before it under this
                # allocation: give the allocation up rather than enumerate every ordering before it
                raise Backjump({"coordination", "temporal"}, f"dead end {st.coord_failures[what]} times: {what}")
        for _, _, o in sorted(scored, key=lambda s: (s[0], s[1])):
            yield o

    def apply(self, st: Representation, var: Conflict, value: tuple) -> Any | None:
        c = _post(st, value)
        if c is None:
            return None
        st.coordinations += 1
        forced = var.pile is not None  # a pile conflict has one ordering: whatever else is decided
        if forced:
            st.forced.append(value)
        return c, forced

    def undo(self, st: Representation, token: Any) -> None:
        c, forced = token
        st.stn.remove_constraint(c)
        st.coordinations -= 1
        if forced:
            st.forced.pop()


def _post(st: Representation, value: tuple, stn: STN | None = None) -> int | None:
    """Post an ordering to the STN (default: the search's); its constraint id, or None when inconsistent."""
    stn = st.stn if stn is None else stn
    kind, a, b = value
    try:
        if kind == "before-pile":
            de = next(v["DE"] for p in st.points.values() for v in p["visits"] if v["hole"] == b)
            assert a.end is not None
            return stn.add_constraint(a.end.p, de, a.end.offset + PILE_MARGIN_S, label=f"{a.label} before pile {b}")
        assert a.end is not None
        return stn.add_constraint(a.end.p, b.start.p, a.end.offset - b.start.offset,
                                  label=f"{a.label} before {b.label}")
    except InconsistentError:
        return None


def _feasible_forced(st: Representation, options: Sequence[tuple]) -> bool:
    """Whether some ordering of ``options`` fits the temporal sub-problem's STN with only the forced
    coordination decisions posted (:attr:`Representation.forced`, the pile orderings: they hold
    under this allocation whatever the other coordination decisions are)."""
    assert st.base_stn is not None
    stn = st.base_stn.copy() if st.forced else st.base_stn
    for v in st.forced:
        if _post(st, v, stn) is None:
            return False
    for o in options:
        c = _post(st, o, stn)
        if c is not None:
            stn.remove_constraint(c)
            return True
    return False


def _describe(c: Conflict) -> str:
    if c.pile is not None:
        return f"{c.first.label} touches the pile of {c.pile}"
    return f"{c.first.label} overlaps {c.second.label if c.second else '?'}"


def _spatial_pairs(st: Representation) -> list[tuple[Occupancy, Occupancy]]:
    """Pairs of occupancies of different rigs whose polygons intersect (STRtree query)."""
    occs = [o for os_ in st.occupancies.values() for o in os_ if o.polygon is not None]
    if not occs:
        return []
    tree = shapely.STRtree([o.polygon for o in occs])
    left, right = tree.query([o.polygon for o in occs], predicate="intersects")
    out = []
    for i, j in zip(left.tolist(), right.tolist()):
        if i < j and occs[i].rig != occs[j].rig:
            out.append((occs[i], occs[j]))
    return out
