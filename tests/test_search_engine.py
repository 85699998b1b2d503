"""The Figure-7 backtracking engine on a toy meta-CSP, and the heuristics' rankings."""
from __future__ import annotations

import math
import time

import pytest

from dp3_cp.instance import Instance, Target
from dp3_cp.patterns import bundled_patterns
from dp3_cp.search.engine import SearchStats, Stalled, Timeout, backtrack
from dp3_cp.search.heuristics import rank_headings, rank_successors
from dp3_cp.topology import hole_points, instance_rows, row_end_distances


class Queens:
    """n-queens as one sub-problem: variable = next row, values = columns, solver = no attack."""

    name = "queens"

    def __init__(self, n):
        self.n = n

    def variables(self, st):
        return [len(st)] if len(st) < self.n else []

    def choose(self, st, vs):
        return vs[0]

    def values(self, st, var):
        return iter(range(self.n))

    def apply(self, st, var, col):
        if any(c == col or abs(c - col) == var - r for r, c in enumerate(st)):
            return None
        st.append(col)
        return col

    def undo(self, st, token):
        assert st.pop() == token


class Parity:
    """A second sub-problem ranked after the first: once all queens stand, the first must be in column 3+."""

    name = "parity"

    def variables(self, st):
        return ["sum"] if len(st) == 6 and not getattr(self, "done", False) else []

    def choose(self, st, vs):
        return vs[0]

    def values(self, st, var):
        return iter(["check"])

    def apply(self, st, var, v):
        if st[0] < 3:
            return None
        self.done = True
        return v

    def undo(self, st, token):
        self.done = False


def test_backtracking_finds_a_solution_and_counts():
    st: list[int] = []
    stats = SearchStats()
    assert backtrack(st, [Queens(6), Parity()], time.monotonic() + 30, stats)
    assert len(st) == 6 and st == [3, 0, 4, 1, 5, 2]  # the first 6-queens solution with st[0] >= 3
    assert all(st[i] != st[j] and abs(st[i] - st[j]) != j - i for i in range(6) for j in range(i + 1, 6))
    assert stats.backtracks > 0 and stats.rejections_by["parity"] == 2 and stats.nodes == 6 + 1 + stats.backtracks
    assert set(stats.time_s) == {"queens", "parity"}


def test_backtracking_exhausts_and_times_out():
    st: list[int] = []
    assert not backtrack(st, [Queens(3)], time.monotonic() + 30)  # 3-queens has no solution
    assert st == []  # every value taken out again
    with pytest.raises(Timeout):
        backtrack([], [Queens(12)], time.monotonic() - 1.0)


class Shallow:
    """Five decisions of 40 values each, where every value of the fourth fails (a dead end found
    anew under each of the 40**3 first three): the search never gets deeper than three."""

    name = "shallow"

    def variables(self, st):
        return [len(st)] if len(st) < 5 else []

    def choose(self, st, vs):
        return vs[0]

    def values(self, st, var):
        return iter(range(40))

    def apply(self, st, var, v):
        if var >= 3:
            return None
        st.append(v)
        return v

    def undo(self, st, token):
        assert st.pop() == token


def test_a_search_that_goes_no_deeper_stalls_and_one_that_does_not_runs_on():
    stats = SearchStats()
    t0 = time.monotonic()
    with pytest.raises(Stalled):
        backtrack([], [Shallow()], t0 + 30.0, stats, stall_s=0.2)
    assert stats.max_depth == 3 and time.monotonic() - t0 < 30.0  # stalled, not timed out
    with pytest.raises(Timeout) as got:  # without a stall time: on to the deadline
        backtrack([], [Shallow()], time.monotonic() + 0.3)
    assert not isinstance(got.value, Stalled)
    with pytest.raises(Timeout) as got:  # a state that counts as advanced (here: depth 3) restarts the clock
        backtrack([], [Shallow()], time.monotonic() + 0.5, stall_s=0.1, advanced=lambda st: len(st) == 3)
    assert not isinstance(got.value, Stalled)
    st: list[int] = []
    assert backtrack(st, [Queens(8)], time.monotonic() + 30.0, stall_s=5.0) and len(st) == 8


def two_rows() -> Instance:
    targets = [Target(f"H{k}_{i}", i * 16.0 + 8.0 * k, 14.0 * k, 15.0) for k in range(2) for i in range(6)]
    fence = ((-8.0, -17.0), (150.0, -17.0), (150.0, 31.0), (-8.0, 31.0))
    return Instance(name="two", geofence=fence, targets=tuple(targets), rigs=(), models={})


def test_successors_prefer_row_neighbours_then_patterns_near_the_fence():
    inst = two_rows()
    _, rows = instance_rows(inst)
    ids, pts = hole_points(inst)
    pos = {h: tuple(p) for h, p in zip(ids, pts)}
    fence = row_end_distances(inst.geofence_polygon(), ids, pts, rows.direction)
    done = {"H0_5", "H0_4"}
    left = set(ids) - done
    ranked = rank_successors("H0_4", "H0_5", left, done, rows, pos, [], fence)
    assert ranked[0] == ("H0_3", "row neighbour") and len(ranked) == len(left)
    # near the fence a pattern's successor comes first
    done = {"H0_5", "H0_4", "H0_3", "H0_2"}
    left = set(ids) - done
    ranked = rank_successors("H0_2", "H0_3", left, done, rows, pos, bundled_patterns(), fence)
    assert ranked[0] == ("H0_1", "pattern u-turn-far")  # u-turn (priority 10) and zigzag agree here
    assert ("H0_0", "pattern skip-return-far") in ranked[:3]
    # a finished row switches to the nearest end of the next row
    done = set(rows.rows[0])
    ranked = rank_successors("H0_0", "H0_1", set(rows.rows[1]), done, rows, pos, [], fence)
    assert ranked[0] == ("H1_0", "row switch")


def test_headings_follow_the_row_then_the_travel_axis():
    inst = two_rows()
    _, rows = instance_rows(inst)
    order = ["H0_5", "H0_4", "H0_3"]
    heading = {"H0_5": 4, "H0_4": 0}
    got = rank_headings("H0_3", list(range(8)), rows, order, heading, 0, 8, travel=math.pi)
    assert got[0] == 0 and sorted(got) == list(range(8))  # like H0_4, reached along the same row
    # a hole entered from another row: the origin's heading, then the headings along the travel axis
    got = rank_headings("H1_0", list(range(8)), rows, ["H0_0", "H1_0"], {"H0_0": 0}, 0, 8,
                        travel=math.atan2(14, 8))
    assert got[0] == 0 and got[1] in (1, 5)
    assert rank_headings("H1_0", [2, 6], rows, ["H1_0"], {}, 4, 8, travel=math.pi / 2)[0] in (2, 6)
