"""The order grown backward (the paper's own formulation: the hole without a predecessor valued by
the hole that precedes it), and the default that tries forward, then backward. Every plan goes
through the verifier."""
from __future__ import annotations

import itertools
import math
from pathlib import Path

from dp3_cp.generate import GeneratorParams, generate
from dp3_cp.instance import load_instance
from dp3_cp.result import FEASIBLE
from dp3_cp.search import solve_search
from dp3_cp.search.motion import Motion
from dp3_cp.search.representation import CountingOracle
from dp3_cp.search.sequencing import Sequencing
from dp3_cp.search.solve import build_representation
from dp3_cp.verify import verify

CORPUS = Path(__file__).resolve().parents[1] / "instances" / "corpus"


def _backward_state(rules=None):
    inst = generate(GeneratorParams(name="two-rows", holes_per_row=(4, 4), rigs=1, rules=rules or {}))
    st = build_representation(inst, CountingOracle(None), [])  # sequencing asks no motion
    st.backward = True
    return inst, st


def test_backward_sequencing_grows_the_order_from_its_end():
    inst, st = _backward_state()
    seq = Sequencing()
    park = (inst.rigs[0].park.x, inst.rigs[0].park.y)
    first = list(seq.values(st, None))
    ends = {r[0] for r in st.rows.rows} | {r[-1] for r in st.rows.rows}
    assert first[0] in ends  # the last hole of the order: a row end, the nearest to the park of its class
    token = seq.apply(st, None, first[0])
    st.heading[first[0]] = 0
    assert st.order == [first[0]] and seq.variables(st) == [first[0]]
    nxt = next(iter(seq.values(st, first[0])))
    seq.apply(st, first[0], nxt)
    assert st.order == [nxt, first[0]]  # the value precedes the hole it was chosen for
    assert st.growing == nxt and st.beside(nxt) == first[0]
    assert Sequencing().variables(st) == []  # the new first hole's heading comes first
    seq.undo(st, nxt)
    seq.undo(st, token)
    assert st.order == []
    assert math.dist(st.pos[first[0]], park) <= max(math.dist(st.pos[h], park) for h in ends)


def test_backward_sequencing_takes_the_drill_last_holes_first():
    _, st = _backward_state(rules={"drill_last": ["T002", "T006"]})
    seq = Sequencing()
    assert set(seq.values(st, None)) == {"T002", "T006"}
    seq.apply(st, None, "T006")
    st.heading["T006"] = 0
    assert list(seq.values(st, "T006")) == ["T002"]  # from anywhere, before every other hole
    seq.apply(st, "T006", "T002")
    st.heading["T002"] = 0
    assert "T002" not in set(seq.values(st, "T002")) and set(seq.values(st, "T002")) <= \
        {t.id for t in st.instance.targets} - {"T002", "T006"}


def test_backward_motion_faces_the_holes_drilled_before():
    _, st = _backward_state()
    row = st.rows.rows[0]
    a, b = row[0], row[1]  # b drilled after a: the rig on a faces away from b
    st.order = [a, b]
    st.heading = {b: 0}
    back = Motion.back(st, a)
    (ax, ay), (bx, by) = st.pos[a], st.pos[b]
    assert abs(math.remainder(back - math.atan2(ay - by, ax - bx), 2 * math.pi)) < 1e-9


def test_backward_search_plans_a_bench_the_forward_order_strands():
    """c27 (rules, 28 holes, 2 rigs): forward, a hole is left that no rig reaches around the piles
    (no plan in 60 s, docs/SEARCH.md); backward, a verified plan in seconds."""
    inst = load_instance(CORPUS / "c27_rules_28h2r.json")
    res = solve_search(inst, time_limit=60, direction="backward")
    assert res.status == FEASIBLE, res.diagnosis
    assert verify(inst, res.plan) == []
    assert res.stats["direction"] == "backward"
    last = inst.rules.drill_last
    order = res.stats["order"]
    assert set(order[len(order) - len(last):]) == set(last)


def test_both_directions_fall_back_to_backward():
    inst = load_instance(CORPUS / "c27_rules_28h2r.json")
    res = solve_search(inst, time_limit=60, forward_share=0.05)
    assert res.status == FEASIBLE, res.diagnosis
    assert verify(inst, res.plan) == []
    phases = res.stats["phases"]
    assert [p["direction"] for p in phases] == ["forward", "forward with breaks", "backward"]
    assert not phases[0]["found"] and not phases[1]["found"] and phases[2]["found"]
    # the forward phase ended at its time limit, or stalled and left its time to the next phases
    assert any(d.startswith(("forward: time limit of", "forward: no deeper than")) for d in res.diagnosis)


class _Oracle:
    """Every motion exists (a stand-in: the test is about the bookkeeping of dead states)."""

    def transition(self, rig_id, origin, dest, piles=frozenset()):
        return object()


def test_a_heading_whose_subtree_never_completed_the_order_is_a_dead_state():
    for backward in (False, True):
        inst = generate(GeneratorParams(name="two-rows", holes_per_row=(4, 4), rigs=1))
        st = build_representation(inst, CountingOracle(_Oracle()), [])
        st.backward = backward
        motion = Motion()
        st.order = ["T002"]
        token = motion.apply(st, "T002", 3)
        assert token is not None and st.heading == {"T002": 3}
        motion.undo(st, token)  # nothing below it asked allocation: dead
        assert st.heading == {} and motion.apply(st, "T002", 3) is None and motion.dead_hits == 1
        token = motion.apply(st, "T002", 4)  # another heading is another state
        assert token is not None
        st.complete_orders += 1  # the order was completed below it (allocation asked): not dead
        motion.undo(st, token)
        token = motion.apply(st, "T002", 4)
        assert token is not None
        motion.undo(st, token)  # this time nothing below it completed the order
        st.order = ["T001", "T002"] if not backward else ["T002", "T001"]
        st.heading = {"T001": 0}
        token = motion.apply(st, "T002", 4)  # the same pose with other holes in the order: not dead
        assert token is not None and motion.dead_hits == 1
        motion.undo(st, token)
        assert motion.apply(st, "T002", 4) is None and motion.dead_hits == 2


def test_a_break_cuts_the_order_and_the_allocation_keeps_the_cut():
    from dp3_cp.runs import allocations, contiguous_splits
    from dp3_cp.search.motion import Break

    inst = generate(GeneratorParams(name="two-rows", holes_per_row=(4, 4), rigs=2))
    st = build_representation(inst, CountingOracle(_Oracle()), [])
    motion = Motion()
    st.order = ["T001", "T002"]
    st.heading = {"T001": 0}
    vals = list(motion.values(st, "T002"))
    plain = [v for v in vals if not isinstance(v, Break)]
    assert vals == plain + [Break(k) for k in plain]  # breaks come after every plain heading
    token = motion.apply(st, "T002", Break(plain[0]))
    assert token is not None and st.breaks == {"T002"} and "T002" not in st.link
    assert not any(isinstance(v, Break) for v in motion.values(st, "T002"))  # 2 rigs: one break at most
    motion.undo(st, token)
    assert st.breaks == set() and st.heading == {"T001": 0}

    order = [f"T{i:03d}" for i in range(1, 9)]
    for k in (2, 3):
        splits = contiguous_splits(order, k, required={5})
        assert splits and all(5 in set(itertools.accumulate(map(len, runs))) for runs, _, _ in splits)
    assert contiguous_splits(order, 2, required={2, 5}) == []  # two cuts, one boundary
    runs = [a.runs for a in allocations(order, ["R1", "R2"], required={6})]
    assert runs and all(sorted(map(len, r.values())) == [2, 6] for r in runs)

    single = generate(GeneratorParams(name="one-rig", holes_per_row=(4, 4), rigs=1))
    st1 = build_representation(single, CountingOracle(_Oracle()), [])
    st1.order, st1.heading = ["T001", "T002"], {"T001": 0}
    assert not any(isinstance(v, Break) for v in Motion().values(st1, "T002"))  # one rig: no cut
