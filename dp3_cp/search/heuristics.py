"""Variable and value ordering heuristics of the DP3-solver (Mansouri et al. 2016, section 5).

Pure ranking functions over the topology (:mod:`dp3_cp.topology`), the
sequence patterns (:mod:`dp3_cp.patterns`) and the current partial plan; the
sub-problems (:mod:`.sequencing`, :mod:`.motion`) call them. Where the holes
form no rows (:attr:`dp3_cp.topology.Rows.structured` false: a random scatter),
the topology's rows are sweep bands (:func:`dp3_cp.topology.sweep_bands`), the
same rankings then sweep the bands in a boustrophedon, and sequence patterns
(placed on rows) are not used. Distances in metres, headings as
indices on the instance's heading grid.
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from ..patterns import SequencePattern, match_patterns
from ..topology import RowEndDistances, Rows


def rank_heads(holes: Sequence[str], rows: Rows, open_set: frozenset[str], pos: Mapping[str, tuple[float, float]],
               starts: Sequence[tuple[float, float]]) -> list[str]:
    """Candidate first holes of the total order, best first: holes next to an open area at an end
    of an outer row (so that a boustrophedon over the rows covers them all), then the other ends of
    the outer rows (a corner hole by the fence is not open, but a boustrophedon begun in a middle
    row splits the holes left into two sides), then other open holes, then other row ends, then
    the rest; ties by distance to the nearest rig start (m)."""
    outer = set()
    if rows.rows:
        for k in {0, len(rows.rows) - 1}:
            outer |= {rows.rows[k][0], rows.rows[k][-1]}
    ends = {r[0] for r in rows.rows} | {r[-1] for r in rows.rows}

    def key(h: str):
        d = min((math.dist(pos[h], s) for s in starts), default=0.0)
        cls = 0 if (h in open_set and h in outer) else 1 if h in outer else 2 if h in open_set \
            else 3 if h in ends else 4
        return (cls, d, h)

    return sorted(holes, key=key)


def rank_successors(tail: str, prev: str | None, unsequenced: set[str] | frozenset[str], sequenced: set[str],
                    rows: Rows, pos: Mapping[str, tuple[float, float]], patterns: Sequence[SequencePattern],
                    fence: RowEndDistances) -> list[tuple[str, str]]:
    """h_seq^val: the holes that may follow ``tail``, best first, each with the reason it ranks there.

    1. the successors prescribed by sequence patterns matched around ``tail`` (pattern order);
    2. the neighbours of ``tail`` along its row, the one continuing the current direction first;
    3. when the row is done, the nearest unsequenced end of an adjacent row (a row switch);
    4. every other unsequenced hole, nearest first.
    """
    out: list[tuple[str, str]] = []
    seen: set[str] = set()

    def add(h: str, why: str) -> None:
        if h in unsequenced and h not in seen:
            seen.add(h)
            out.append((h, why))

    if patterns:
        for m in match_patterns(patterns, rows, tail, sequenced, fence):
            add(m.successor, f"pattern {m.pattern.name}")
    row_of, pos_of = rows.row_of(), rows.position_of()
    if tail in row_of:
        k, i = row_of[tail], pos_of[tail]
        row = rows.rows[k]
        step = 0
        if prev is not None and row_of.get(prev) == k:
            step = i - pos_of[prev]
        nbrs = [j for j in (i + (1 if step >= 0 else -1), i - (1 if step >= 0 else -1)) if 0 <= j < len(row)]
        for j in nbrs:
            add(row[j], "row neighbour")
        if not any(h in unsequenced for h in row):
            ends = []
            for kk in (k - 1, k + 1):
                if 0 <= kk < len(rows.rows):
                    left = [h for h in rows.rows[kk] if h in unsequenced]
                    if left:
                        ends += [left[0], left[-1]]
            for h in sorted(ends, key=lambda h: math.dist(pos[h], pos[tail])):
                add(h, "row switch")
    for h in sorted(unsequenced, key=lambda h: (math.dist(pos[h], pos[tail]), h)):
        add(h, "nearest")
    return out


def rank_headings(hole: str, allowed: Sequence[int], rows: Rows, order: Sequence[str], heading: Mapping[str, int],
                  origin_heading: int | None, n_headings: int, travel: float | None = None,
                  offset: float = 0.0, back: float | None = None) -> list[int]:
    """h_mp^val: approach headings for ``hole`` (the last of ``order``), best first.

    Headings like those of the same row: first those of the holes reached along the same row
    (from a neighbour in the row), most recent first; then those of holes reached along other
    rows in the same sense of travel; then the origin's heading (the predecessor's, or the rig's
    start heading for the first hole); then the rest by how well their axis lines up with the
    direction of travel ``travel`` (rad, origin to hole; a rig drives in forward or backs in),
    ties by closeness to the origin's heading. ``offset``: the grid's first heading (rad).

    ``back`` (rad): the direction of the drilled ground the rig should face (it backs out of a
    hole, so facing the holes drilled before it leaves it reversing into undrilled ground, the
    way the CP planner's constructive start drives its rows); when given, the allowed heading
    nearest it comes first, before the headings of the same row.
    """
    row_of, pos_of = rows.row_of(), rows.position_of()

    def sense(i: int) -> int | None:
        h, p = order[i], order[i - 1] if i > 0 else None
        if p is None or row_of.get(h) is None or row_of.get(h) != row_of.get(p):
            return None
        return 1 if pos_of[h] > pos_of[p] else -1

    me = len(order) - 1
    my_sense = sense(me)
    same_row: list[int] = []
    same_sense: list[int] = []
    for i in range(me - 1, -1, -1):
        h = order[i]
        sg = sense(i)
        if sg is None or h not in heading:
            continue
        if row_of.get(h) == row_of.get(hole) and sg == my_sense:
            same_row.append(heading[h])
        elif my_sense is not None and sg == my_sense:
            same_sense.append(heading[h])
    out: list[int] = []
    step = 2 * math.pi / n_headings
    if back is not None and allowed:
        def gap(h: int) -> float:
            d = (offset + h * step - back) % (2 * math.pi)
            return min(d, 2 * math.pi - d)
        out.append(min(allowed, key=lambda h: (round(gap(h), 6), h)))
    for h in same_row + same_sense + ([origin_heading] if origin_heading is not None else []):
        if h in allowed and h not in out:
            out.append(h)
    ref = origin_heading if origin_heading is not None else 0

    def axis_gap(h: int) -> float:
        if travel is None:
            return 0.0
        d = (offset + h * step - travel) % math.pi
        return round(min(d, math.pi - d), 6)

    for h in sorted(allowed, key=lambda h: (axis_gap(h), min((h - ref) % n_headings, (ref - h) % n_headings), h)):
        if h not in out:
            out.append(h)
    return out


def overlap_start(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Start (s) of the overlap of two time intervals."""
    return max(a[0], b[0])


def earliest_first(conflicts: Sequence, starts: np.ndarray) -> int:
    """h_coord^var: index of the conflict whose overlap begins first (the least flexible one)."""
    return int(np.argmin(starts))

