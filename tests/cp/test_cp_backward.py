"""The routes built backwards from the park poses (dp3_cp.cp.backward): every hole once, no motion
over a pile that exists when it is driven, and a verified plan once coordinated."""
from __future__ import annotations

from dataclasses import replace

from dp3_cp.cp.arcs import build_arcs
from dp3_cp.cp.backward import backward_routes
from dp3_cp.cp.coordinate import coordinate
from dp3_cp.cp.headings import Steps, prefer_routed
from dp3_cp.cp.improve import realise_checked
from dp3_cp.cp.space import build_space
from dp3_cp.instance import load_instance
from dp3_cp.verify import verify

from .conftest import oracle_for


def _built(inst, asks=0):
    o = oracle_for(inst)
    arcs = build_arcs(inst, o)
    steps = Steps(arcs, o, reuse=True)
    return o, arcs, steps, backward_routes(inst, steps, asks=asks)


def _check_construction(inst, arcs, b):
    """Every hole in exactly one route (a rig it may go to), each motion chosen ends where the next
    hole starts, and none but the forced ones touches a pile of the same rig's earlier holes, nor
    its footprint while drilling covers one; out of a drill-last hole, every hole not drilled last is
    a pile."""
    holes = [h for seq in b.routes.values() for h in seq]
    assert sorted(holes) == sorted(t.id for t in inst.targets)
    lasts = set(inst.rules.drill_last)
    others = {t.id for t in inst.targets} - lasts
    for r, seq in b.routes.items():
        assert all(inst.may_drill(r, h) for h in seq)
        taken = [h for h in seq if h not in b.rest]
        moves = b.moves[r]
        assert [m.origin.ref for m in moves] == taken
        assert all(m.origin.heading == b.heading[m.origin.ref] for m in moves)
        if moves:
            assert moves[-1].dest.kind == "park" and moves[-1].dest.ref == r
        for k, m in enumerate(moves):
            if k + 1 < len(moves):
                assert m.dest == moves[k + 1].origin, m.name
            before = set(seq[:seq.index(m.origin.ref)])
            if m.origin.ref in lasts:
                before |= others
            dwell = arcs.dwell_touches[arcs.group_of[r]].get((m.origin.ref, m.origin.heading), frozenset())
            if m.origin.ref not in b.forced:
                assert not (m.touches & before), m.name
                assert not (dwell & before), m.name


def _c11(root, **rules):
    """The first corpus c11 (16 holes in three rows beside a notch of the fence, two rigs, forbid and
    heading rules) with its rules changed."""
    inst = load_instance(root / "tests" / "data" / "c11_final_hole_boxed_in.json")
    return replace(inst, rules=replace(inst.rules, **rules))


def test_backward_routes_are_clear_of_the_piles_and_verify(root):
    """On the first corpus c11 without its drill-last rule, the routes built backwards hold every
    hole once, no motion crosses a pile of the rig's own earlier holes, and they coordinate into a
    verified plan."""
    inst = _c11(root, drill_last=())
    o, arcs, steps, b = _built(inst, asks=10)
    _check_construction(inst, arcs, b)
    assert not b.rest
    size = len(inst.settings.heading_grid_deg())
    out = coordinate(inst, o, arcs, build_space(inst, o, arcs), b.routes,
                     {r: prefer_routed(b.heading, size) for r in b.routes}, steps=steps, dp=True)
    assert isinstance(out, tuple), out
    rz, problems = realise_checked(inst, o, out[1].schedules, verify)
    assert not problems, problems[:3]


def test_backward_routes_honour_forbid_rules_and_drill_last(root):
    """With R2 barred from four holes as well as R1 from three, and T024 drilled last (out of it,
    every other hole is a pile), the construction gives the barred holes to the other rig and drills
    T024 last."""
    inst = load_instance(root / "tests" / "data" / "c11_final_hole_boxed_in.json")
    barred = frozenset(sorted(t.id for t in inst.targets)[:4])
    inst = _c11(root, drill_last=("T024",), forbid={**inst.rules.forbid, "R2": barred})
    o, arcs, steps, b = _built(inst, asks=20)
    _check_construction(inst, arcs, b)
    assert not (set(b.routes["R2"]) & barred)
    assert not b.rest
    r = next(r for r, seq in b.routes.items() if "T024" in seq)
    assert b.routes[r][-1] == "T024"
