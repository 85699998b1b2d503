"""Coordination gives an allocation up at the first dead end that no ordering could avoid given the
forced decisions (a move that touches a pile must end before the pile appears: it holds whatever
else coordination decides), instead of enumerating every ordering posted before it.

The scenario is the start-area deadlock of bench53, on a hand-built STN (s): rig B's move touches
the pile of rig A's first hole H, so A may only drill H after B's move; A's start footprint meets
that same move, so A must also leave its start before B's move begins."""
from __future__ import annotations

from types import SimpleNamespace

import pytest
from shapely.geometry import box

from dp3_cp.search.engine import Backjump
from dp3_cp.search.coordination import Conflict, Coordination
from dp3_cp.search.representation import Occupancy, TimeRef
from dp3_cp.stn import ORIGIN, STN


def _state():
    stn = STN()
    s_a = stn.add_point("A.H.S")  # A leaves its start pose for H
    de_a = stn.add_point("A.H.DE")
    stn.add_constraint(s_a, de_a, 10.0, 10.0, "A move to H, level, drill")
    m0, m1 = stn.add_point("B.move.S"), stn.add_point("B.move.A")
    stn.add_constraint(ORIGIN, m0, 20.0, label="B's move starts at 20 s at the earliest")
    stn.add_constraint(m0, m1, 50.0, 50.0, "B's move takes 50 s")
    fp = box(0, 0, 1, 1)
    a_start = Occupancy("A", "start", "A start", fp, TimeRef(ORIGIN), TimeRef(s_a))
    b_move = Occupancy("B", "sweep", "B move [0]", fp, TimeRef(m0), TimeRef(m1))
    b_whole = Occupancy("B", "move", "B move", None, TimeRef(m0), TimeRef(m1), frozenset({"H"}))
    st = SimpleNamespace(stn=stn, base_stn=stn.copy(), forced=[], coord_failures={}, coordinations=0,
                         ttc=lambda: 0.0,  # value order only; one value here
                         points={"A": {"visits": [{"hole": "H", "DE": de_a}]}})
    return st, Conflict(b_whole, None, "H", 0.0), Conflict(a_start, b_move, None, 20.0)


def test_dead_end_under_a_forced_pile_ordering_jumps_back_at_once():
    st, pile, start = _state()
    coord = Coordination(max_dead_ends=4)
    value = next(iter(coord.values(st, pile)))
    token = coord.apply(st, pile, value)
    assert token is not None and st.forced == [value]
    # A must wait for B's move (pile) and leave before it (start area): no ordering is left
    with pytest.raises(Backjump) as jump:
        list(coord.values(st, start))
    assert "unresolvable" in str(jump.value) and jump.value.skip == {"coordination", "temporal"}
    coord.undo(st, token)
    assert st.forced == [] and st.coordinations == 0
    # without the pile ordering, A leaves its start first: the start conflict has its value back
    assert [v[1].label for v in coord.values(st, start)] == ["A start"]


def test_dead_end_under_a_chosen_ordering_is_not_given_up_at_once():
    st, _, start = _state()
    coord = Coordination(max_dead_ends=4)
    # the same constraint posted as a chosen (not forced) ordering: an earlier choice that
    # backtracking may revise, so the dead end is counted and the search backtracks normally
    c = st.stn.add_constraint(start.second.end.p, st.points["A"]["visits"][0]["DE"], 0.01,
                              label="chosen: B's move ends before A drills H")
    assert list(coord.values(st, start)) == []
    assert st.coord_failures == {"A start overlaps B move [0]": 1}
    st.stn.remove_constraint(c)
