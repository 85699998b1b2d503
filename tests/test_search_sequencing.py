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
