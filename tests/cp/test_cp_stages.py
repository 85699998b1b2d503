"""The planner's stages one by one: routing (rules kept, every hole once), the pile-aware heading
DP of the coordination, the bounds, and a whole solve on a bench drawn unlike the bundled ones
(rigs starting on both sides); every plan through the verifier."""
from __future__ import annotations

import json
import math

import pytest

from dp3_cp import load_instance, verify
from dp3_cp.cp import solve_cp
from dp3_cp.cp.arcs import build_arcs
from dp3_cp.cp.bounds import assignment_bound, lower_bound, routing_bound
from dp3_cp.cp.headings import Steps, prefer_routed, route_dp
from dp3_cp.cp.route import SPAN_WEIGHT, Router

from .conftest import ROOT, oracle_for


def _routes_ok(inst, routes) -> None:
    seen = [h for seq in routes.sequences().values() for h in seq]
    assert sorted(seen) == sorted(t.id for t in inst.targets)  # every hole exactly once
    for r, seq in routes.sequences().items():
        assert all(inst.may_drill(r, h) for h in seq)
        last = set(inst.rules.drill_last)
        tail = [h in last for h in seq]
        assert tail == sorted(tail)  # drill-last holes only at the end of a route
    for r, visits in routes.visits.items():
        for h, b in visits:
            assert b in build_arcs(inst, oracle_for(inst)).headings[h]


def test_routing_keeps_the_rules(bench):
    inst = bench("tiny_rules")
    arcs = build_arcs(inst, oracle_for(inst))
    router = Router(inst, arcs)
    routes = router.solve(2.0)
    assert routes is not None
    _routes_ok(inst, routes)
    assert "T001" not in routes.sequences()["R2"]  # forbid
    # a ban moves the hole to the other rig, the routes stay complete
    owner = next(r for r, seq in routes.sequences().items() if "T003" in seq)
    assert router.ban(owner, "T003")
    again = router.solve(2.0, initial=routes.sequences())
    assert again is not None
    _routes_ok(inst, again)
    assert "T003" not in again.sequences()[owner]


def test_routing_keeps_a_precedence_whichever_rigs_drill_the_holes(bench):
    """``precede(a, x)``: the routing's time at ``a`` is at most its time at ``x`` (on one rig: ``a`` first)."""
    inst = bench("tiny8")
    arcs = build_arcs(inst, oracle_for(inst))
    router = Router(inst, arcs)
    seqs = router.solve(2.0).sequences()
    rig, seq = next((r, s) for r, s in seqs.items() if len(s) >= 2)
    a, x = seq[-1], seq[0]  # the rig's last hole before its first
    assert router.precede(a, x) and not router.precede(a, x)
    routes = router.solve(2.0, initial=seqs)
    assert routes is not None
    _routes_ok(inst, routes)
    again = routes.sequences()
    owner = {h: r for r, s in again.items() for h in s}
    if owner[a] == owner[x]:
        assert again[owner[a]].index(a) < again[owner[a]].index(x)
    assert router.relax() and not router.before


def test_heading_dp_leaves_a_drill_last_hole_around_every_other_pile(root):
    """Out of a drill-last hole every hole not drilled last is a pile, whichever rig drilled it. On the
    first corpus c11 every table motion from drill-last T034 to R1's park pose crosses such a hole; the
    DP takes none of them (it asks the oracle around those piles, or finds no chain)."""
    inst = load_instance(root / "tests" / "data" / "c11_final_hole_boxed_in.json")
    o = oracle_for(inst)
    arcs = build_arcs(inst, o)
    others = {t.id for t in inst.targets} - set(inst.rules.drill_last)
    assert arcs.park["R1"]["T034"] and all(op.touches & others for op in arcs.park["R1"]["T034"])
    steps = Steps(arcs, o, reuse=True)
    got = route_dp(inst, steps, "R1", ["T034"], prefer_routed({}, 8))
    if got is None:
        assert steps.stuck["R1"] == [1]  # the park leg
    else:
        assert not (got[1].touches & others), got[1].name


def test_exit_blockers_name_the_piles_that_close_every_way_out(root):
    """On the first corpus c11, T036 (headings 90 / 270 deg, beside the fence) can only back out over T024:
    with T024's pile every table motion out of it is blocked, with another pile or none one is free."""
    from dp3_cp.cp.reorder import exit_blockers
    inst = load_instance(root / "tests" / "data" / "c11_final_hole_boxed_in.json")
    arcs = build_arcs(inst, oracle_for(inst))
    assert exit_blockers(arcs, "R1", "T036", frozenset({"T024"})) == ["T024"]
    assert exit_blockers(arcs, "R1", "T036", frozenset({"T024", "T012"})) == ["T024"]
    assert exit_blockers(arcs, "R1", "T036", frozenset({"T023"})) == []
    assert exit_blockers(arcs, "R1", "T036", frozenset()) == []


def test_order_repair_moves_a_hole_so_that_no_motion_crosses_an_own_pile(root):
    """On the first corpus c11, R1 drilling T024, then T036, then T023 has no chain of motions around its
    own piles (T036 backs out only over T024). The repair finds an order of the same holes whose chain
    exists, and in that chain no motion touches a pile drilled before it."""
    from dp3_cp.cp.reorder import repair_order
    inst = load_instance(root / "tests" / "data" / "c11_final_hole_boxed_in.json")
    o = oracle_for(inst)
    arcs = build_arcs(inst, o)
    steps = Steps(arcs, o, reuse=True)
    seq = ["T024", "T036", "T023"]

    def chain(order):
        return route_dp(inst, steps, "R1", order, prefer_routed({}, 8))

    assert chain(seq) is None and steps.stuck["R1"]
    got = repair_order(inst, arcs, "R1", seq, chain, lambda: steps.stuck.get("R1", []))
    assert got is not None
    order, (opts, park) = got
    assert sorted(order) == sorted(seq) and order != seq
    assert [o_.dest.ref for o_ in opts] == order
    for k, o_ in enumerate(opts):
        assert not (o_.touches & (set(order[:k]) - {order[k]})), o_.name
    assert park is not None and not (park.touches & set(order[:-1]))


def test_peeling_builds_an_order_backwards_in_which_no_motion_crosses_an_own_pile(root):
    """On the first corpus c11, R1 drilling its holes column by column from the left end has no chain
    around its own piles (the park pose is at the right, past T036 and T024, whose piles close the
    way). Built backwards from the park pose, the same holes get an order whose chain exists: no
    motion touches a pile drilled before it, and the park leg none but the last hole's."""
    from dp3_cp.cp.peel import peel_order
    inst = load_instance(root / "tests" / "data" / "c11_final_hole_boxed_in.json")
    o = oracle_for(inst)
    arcs = build_arcs(inst, o)
    steps = Steps(arcs, o, reuse=True)
    seq = ["T012", "T024", "T036", "T011", "T023", "T010", "T022", "T009", "T021", "T008", "T007"]
    assert route_dp(inst, steps, "R1", seq, prefer_routed({}, 8)) is None and steps.stuck["R1"]
    order = peel_order(inst, steps, "R1", seq)
    assert order is not None and sorted(order) == sorted(seq) and order != seq
    got = route_dp(inst, steps, "R1", order, prefer_routed({}, 8))
    assert got is not None
    opts, park = got
    assert [o_.dest.ref for o_ in opts] == order
    for k, o_ in enumerate(opts):
        assert not (o_.touches & (set(order[:k]) - {order[k]})), o_.name
    assert park is not None and not (park.touches & set(order[:-1]))


def test_peeling_keeps_drill_last_holes_at_the_end(root):
    """A drill-last hole stays at the end of a peeled order, wherever the order given has it, and the
    order's chain exists (out of the drill-last hole every other hole of the bench is a pile)."""
    from dp3_cp.cp.peel import peel_order
    inst = load_instance(root / "tests" / "data" / "c11_final_hole_boxed_in.json")
    o = oracle_for(inst)
    steps = Steps(build_arcs(inst, o), o, reuse=True)
    seq = ["T034", "T012", "T024", "T023", "T022"]
    order = peel_order(inst, steps, "R1", seq, asks=8)
    assert order is not None and sorted(order) == sorted(seq)
    assert order[-1] == "T034"
    assert route_dp(inst, steps, "R1", order, prefer_routed({}, 8)) is not None


def test_routing_reinserts_a_dropped_neighbourhood(bench):
    inst = bench("tiny8")
    arcs = build_arcs(inst, oracle_for(inst))
    router = Router(inst, arcs)
    routes = router.solve(2.0)
    drop = set(list(routes.sequences().values())[0][:2])
    again = router.solve(2.0, initial=routes.sequences(), drop=drop)
    assert again is not None
    _routes_ok(inst, again)


def test_dropped_holes_go_back_where_the_routing_objective_grows_least(bench):
    """The greedy re-insertion that starts the local search of a neighbourhood: every dropped hole back
    once, the rules kept, and each at the cheapest place (checked by trying every rig, place and node)."""
    inst = bench("tiny_rules")
    arcs = build_arcs(inst, oracle_for(inst))
    router = Router(inst, arcs)
    rigs = [r.id for r in inst.rigs]
    seqs = router.solve(2.0).sequences()
    last = set(inst.rules.drill_last)
    drop = [seqs[rigs[0]][0], next(h for h in last)]  # a first hole and a drill-last one
    kept = [[router.of_hole[h][0] for h in seqs[r] if h not in drop] for r in rigs]
    full = router._reinserted(rigs, kept, drop)
    holes = [[router.nodes[k][0] for k in ks] for ks in full]
    assert sorted(h for hs in holes for h in hs) == sorted(t.id for t in inst.targets)
    for r, hs in zip(rigs, holes):
        assert all(inst.may_drill(r, h) for h in hs)
        tail = [h in last for h in hs]
        assert tail == sorted(tail)

    def objective(routes):
        ends = []
        for r, ks in zip(rigs, routes):
            m, p = router.matrix(arcs.group_of[r]), [router.start_node[r], *ks, router.end_node[r]]
            ends.append(sum(int(m[a, b]) for a, b in zip(p, p[1:])))
        return SPAN_WEIGHT * max(ends) + sum(ends)
    first = router._reinserted(rigs, kept, drop[:1])  # one hole: brute force over every insertion
    tries = []
    for v, r in enumerate(rigs):
        if not inst.may_drill(r, drop[0]):
            continue
        for i in range(len(kept[v]) + 1):
            for k in router.of_hole[drop[0]]:
                trial = [list(ks) for ks in kept]
                trial[v].insert(i, k)
                if not any(router.nodes[q][0] in last for q in trial[v][:i]):
                    tries.append(objective(trial))
    assert objective(first) == min(tries)


def test_heading_dp_never_drives_over_its_own_piles(bench):
    inst = bench("tiny8")
    o = oracle_for(inst)
    arcs = build_arcs(inst, o)
    routes = Router(inst, arcs).solve(2.0)
    steps = Steps(arcs, o, reuse=True)
    size = len(inst.settings.heading_grid_deg())
    for r, seq in routes.sequences().items():
        got = route_dp(inst, steps, r, seq, prefer_routed(routes.headings(), size), asks=4)
        assert got is not None, steps.deepest
        chain, park = got
        assert [opt.dest.ref for opt in chain] == seq
        for p, opt in enumerate(chain):
            assert not (opt.touches & set(seq[:p])), (r, p, opt.name)
        if seq:
            assert park is not None and not (park.touches & set(seq[:-1]))


def test_heading_dp_names_where_it_is_stuck(bench):
    inst = bench("tiny8")
    o = oracle_for(inst)
    arcs = build_arcs(inst, o)
    routes = Router(inst, arcs).solve(2.0)
    r, seq = next((r, s) for r, s in routes.sequences().items() if len(s) >= 2)
    # every hole's every pile counts as another rig's hole to keep clear of: no chain at all
    steps = Steps(arcs, o, reuse=True)
    got = route_dp(inst, steps, r, seq, prefer_routed(routes.headings(), 8),
                   avoid=frozenset(t.id for t in inst.targets) - set(seq[:1]), asks=0)
    if got is None:
        assert 0 <= steps.deepest[r] <= len(seq)


def test_bounds_are_below_a_verified_plan(bench):
    inst = bench("tiny8")
    res = solve_cp(inst, time_limit=30, oracle=oracle_for(inst), target_ttc_s=math.inf)  # a first verified plan
    assert res.plan is not None
    assert verify(inst, res.plan) == []
    a = assignment_bound(inst, time_limit=2.0).ttc_s
    r = routing_bound(inst, time_limit=2.0).ttc_s
    both = lower_bound(inst, time_limit=4.0).ttc_s
    assert 0 < a <= res.ttc_s + 1e-6 and 0 < r <= res.ttc_s + 1e-6
    assert both >= max(a, r) - 0.2  # the larger of the two (each solved again within its own time)
    assert res.lower_bound_s <= res.ttc_s + 1e-6


def test_rules_make_the_routing_bound_infeasible_when_no_rig_may_drill(bench, tmp_path):
    data = json.loads((ROOT / "instances" / "tiny_rules.json").read_text())
    data["rules"]["forbid"] = {"R1": ["T001"], "R2": ["T001"]}
    path = tmp_path / "nobody.json"
    path.write_text(json.dumps(data))
    inst = load_instance(path)
    assert routing_bound(inst, time_limit=1.0).infeasible


@pytest.mark.slow
def test_rigs_starting_on_both_sides_get_a_verified_plan(tmp_path):
    data = json.loads((ROOT / "instances" / "tiny8.json").read_text())
    xs = [t["x"] for t in data["targets"]]
    lo, hi = min(xs), max(xs)
    fence = data["geofence"]
    width = max(p[0] for p in fence) - hi  # the open strip beyond the row ends
    for p in fence:  # the same open strip before the row starts
        if p[0] < lo:
            p[0] = lo - width
    rig = data["rigs"][1]
    for key in ("start", "park"):
        pose = rig[key]
        pose["x"] = lo - (pose["x"] - hi)
        pose["heading_deg"] = (180.0 - pose["heading_deg"]) % 360.0
    data["name"] = "tiny8_both_sides"
    path = tmp_path / "both.json"
    path.write_text(json.dumps(data))
    inst = load_instance(path)
    res = solve_cp(inst, time_limit=25, oracle=oracle_for(inst), pool=3)
    assert res.plan is not None, res.diagnosis
    assert verify(inst, res.plan) == []
    assert res.pool and res.pool[0].ttc_s == pytest.approx(res.ttc_s)
    for plan in res.pool:
        assert verify(inst, plan) == []
    assert [p.ttc_s for p in res.pool] == sorted(p.ttc_s for p in res.pool)


def test_a_blocked_step_is_told_to_the_routing_as_what_it_is(bench):
    """The first plan's answer to a rig with no motion at a step of its route: the hole pair forbidden
    (in the middle), the start leg or the park leg forbidden (at either end), each named."""
    from dp3_cp.cp.firstplan import _no_motion
    inst = bench("tiny8")
    arcs = build_arcs(inst, oracle_for(inst))
    router = Router(inst, arcs)
    rig = inst.rigs[0].id
    seq = [t.id for t in inst.targets[:3]]
    said = _no_motion(arcs, router, rig, seq, 2)
    assert (arcs.group_of[rig], seq[1], seq[2]) in router.forbidden and seq[1] in said and seq[2] in said
    assert "start pose" in _no_motion(arcs, router, rig, seq, 0)
    assert (rig, "start", seq[0]) in router.forbidden_legs
    assert "park pose" in _no_motion(arcs, router, rig, seq, 3)
    assert (rig, "park", seq[-1]) in router.forbidden_legs


def test_coordination_takes_a_route_around_a_hole_another_rig_waits_for(root, monkeypatch):
    """On corpus c11 with these routes, R2's motions touch R1's T022, so R1 waits to drill it until R2
    has passed (TTC 9 406 s timed as routed). The coordination takes R2 around T022 instead; the plan is
    shorter, and it verifies."""
    from dp3_cp.cp import coordinate as coord
    from dp3_cp.cp.improve import realise_checked
    from dp3_cp.cp.space import build_space
    inst = load_instance(root / "instances" / "corpus" / "c11_l_fence_16h2r.json")
    o = oracle_for(inst)
    arcs = build_arcs(inst, o)
    space = build_space(inst, o, arcs)
    seqs = {"R1": ["T011", "T022", "T010", "T023", "T035", "T036", "T012", "T024"],
            "R2": ["T008", "T009", "T020", "T021", "T034", "T033", "T032", "T007"]}
    heads = {"T011": 3, "T022": 1, "T010": 4, "T023": 6, "T035": 4, "T036": 2, "T012": 6, "T024": 4,
             "T008": 7, "T009": 7, "T020": 4, "T021": 4, "T034": 1, "T033": 0, "T032": 0, "T007": 5}
    prefer = {r: prefer_routed(heads, 8) for r in seqs}

    def timed():
        out = coord.coordinate(inst, o, arcs, space, {r: list(s) for r, s in seqs.items()}, prefer, dp=True)
        assert isinstance(out, tuple)
        return out[1]

    monkeypatch.setattr(coord, "WAIT_REPAIRS", 0)
    as_routed = timed()
    monkeypatch.setattr(coord, "WAIT_REPAIRS", 6)
    fewer = timed()
    assert as_routed.backward and fewer.ttc_s < as_routed.ttc_s - 600.0
    for tm in (as_routed, fewer):
        rz, problems = realise_checked(inst, o, tm.schedules, verify)
        assert problems == [] and abs(rz.plan.ttc_s - tm.ttc_s) < 1.0
