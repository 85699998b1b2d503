"""The sequencing sub-problem refuses a next hole that would strand holes (cut them off from the
rest of the unsequenced holes in the neighbour graph), e.g. a row switch past the row's fence end."""
from __future__ import annotations

from dp3_cp.generate import GeneratorParams, Margins, generate
from dp3_cp.search.representation import CountingOracle
from dp3_cp.search.sequencing import Sequencing
from dp3_cp.search.solve import build_representation


def _state():
    # two staggered rows: T001-T003 at y = 0, T004-T006 at y = 14 (T004 at the fence end)
    inst = generate(GeneratorParams(name="two-rows", holes_per_row=(3, 3), rigs=1, margins=Margins(16, 40, 17, 17)))
    st = build_representation(inst, CountingOracle(None), [])  # sequencing asks no motion
    st.order = ["T003", "T002", "T001"]
    st.heading = {h: 0 for h in st.order}
    return st


def test_a_row_switch_that_strands_the_fence_end_hole_is_refused():
    st = _state()
    seq = Sequencing()
    vals = list(seq.values(st, "T001"))
    assert "T005" not in vals and seq.stranding == 1  # T005 would leave T004 cut off from T006
    assert vals[0] == "T004" and "T006" in vals  # the row's end, then a jump that strands nothing
    loose = list(Sequencing(keep_connected=False).values(st, "T001"))
    assert "T005" in loose and set(vals) < set(loose)


def test_with_nothing_left_within_reach_the_nearest_holes_beyond_it_come():
    st = _state()
    st.order = ["T001", "T002", "T003", "T004", "T005"]
    st.heading = {h: 0 for h in st.order}
    reach = 2.0 * st.graph.graph["threshold"]
    st.pos["T006"] = (st.pos["T005"][0] + 3 * reach, st.pos["T005"][1])  # a group of its own, far off
    assert list(Sequencing(jumps=0).values(st, "T005")) == []  # the old dead end
    assert list(Sequencing().values(st, "T005")) == ["T006"]
    st.order.remove("T004")
    st.heading.pop("T004")
    assert "T006" not in list(Sequencing().values(st, "T005"))  # T004 is within reach: no jump
