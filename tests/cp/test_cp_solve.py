"""End-to-end CP planner runs: every plan goes through the verifier.

Benches: the bundled tiny ones, purpose-made ones for constraint families
(two rigs whose paths cross, a pile that blocks the short way), the rules
bench, the infeasible bench (CLI exit 3 with its reason).
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from dp3_cp.cli.main import main as dp3_main
from dp3_cp.cp.solve import solve_cp
from dp3_cp.instance import Instance, Pose, Rig, Rules, Settings, Target, load_rig_model
from dp3_cp.plan import load_plan
from dp3_cp.result import FEASIBLE, INFEASIBLE, OPTIMAL
from dp3_cp.verify import verify

MODELS = Path(__file__).resolve().parent.parent.parent / "models"


def _solve(inst: Instance, oracle, time_limit: float = 15.0, first: bool = False):
    """Solve, check the result and the plan through the verifier; ``first``: stop at the first verified plan."""
    res = solve_cp(inst, time_limit=time_limit, workers=2, seed=0, oracle=oracle(inst),
                   target_ttc_s=math.inf if first else None)
    assert res.status in (OPTIMAL, FEASIBLE), res.summary()
    assert res.plan is not None
    assert verify(inst, res.plan) == []
    assert res.lower_bound_s is not None and res.ttc_s >= res.lower_bound_s - 1e-6
    assert abs(res.plan.ttc_s - res.ttc_s) < 1e-6
    assert res.plan.solver["lower_bound_s"] == res.lower_bound_s
    return res


def _custom(name, targets, rigs, fence, rules=Rules()) -> Instance:
    model = load_rig_model(MODELS / "pitviper-311.json")
    return Instance(name, fence, tuple(targets), tuple(rigs), {model.name: model}, Settings(), rules)


@pytest.mark.parametrize("name", ["tiny1", "tiny2_row", "tiny4", "tiny8"])
def test_tiny_benches_get_verified_plans(bench, oracle, name):
    _solve(bench(name), oracle, time_limit=30.0, first=True)  # the 2-rig ones take 5-15 s to a first plan


def test_rules_bench_keeps_drill_last_forbid_and_headings(bench, oracle):
    inst = bench("tiny_rules")
    res = _solve(inst, oracle, time_limit=30.0, first=True)
    drills = res.plan.drill_legs()
    for last in inst.rules.drill_last:
        assert all(drills[last][1].t_start >= a.t_start for t, (_, a) in drills.items())
    for rig, holes in inst.rules.forbid.items():
        assert not set(res.plan.rig(rig).drilled()) & holes
    for tid, allowed in inst.rules.headings.items():
        arrivals = [m for r in res.plan.rigs for m in r.moves() if m.dest == tid]
        h = math.degrees(arrivals[0].path[-1, 3]) % 360.0
        assert any(min(abs(h - a) % 360.0, 360.0 - abs(h - a) % 360.0) < 0.5 for a in allowed)


def test_crossing_rigs_get_a_verified_plan(oracle):
    """R1 crosses the bench west to east, R2 north to south, each drilling one hole on the way:
    their motions meet at the centre at about the same time unless one yields."""
    fence = ((-50.0, -50.0), (50.0, -50.0), (50.0, 50.0), (-50.0, 50.0))
    targets = [Target("T1", -18.0, 0.0, 15.0), Target("T2", 0.0, 18.0, 15.0)]
    rigs = [Rig("R1", "pitviper-311", Pose.from_deg(-35.0, 0.0, 0.0), Pose.from_deg(44.0, 0.0, 0.0)),
            Rig("R2", "pitviper-311", Pose.from_deg(0.0, 35.0, 270.0), Pose.from_deg(0.0, -44.0, 270.0))]
    inst = _custom("cross", targets, rigs, fence, Rules(forbid={"R1": frozenset({"T2"}), "R2": frozenset({"T1"})}))
    res = _solve(inst, oracle, time_limit=40.0, first=True)
    # the verifier (run by _solve) found no footprint overlap: the routes or the times kept them apart
    assert res.plan.rig("R1").drilled() == ["T1"] and res.plan.rig("R2").drilled() == ["T2"]


def test_pile_blocks_the_straight_way(oracle):
    """One rig, a row A K B; A and B are drilled last, so K's pile stands between them when the
    rig drives from one to the other: the motion must go around it."""
    fence = ((-40.0, -30.0), (75.0, -30.0), (75.0, 30.0), (-40.0, 30.0))
    targets = [Target("A", 0.0, 0.0, 15.0), Target("K", 16.0, 0.0, 15.0), Target("B", 32.0, 0.0, 15.0)]
    rigs = [Rig("R1", "pitviper-311", Pose.from_deg(-25.0, -15.0, 0.0), Pose.from_deg(60.0, -15.0, 0.0))]
    inst = _custom("pile", targets, rigs, fence, Rules(drill_last=("A", "B")))
    res = _solve(inst, oracle, time_limit=40.0, first=True)
    order = res.plan.rig("R1").drilled()
    assert order[0] == "K"
    move = next(m for m in res.plan.rig("R1").moves() if {m.origin, m.dest} == {"A", "B"})
    k = inst.target("K")
    # the bit passed K's pile at a distance: the footprint (5.6 m wide) could not have run straight over it
    assert min(math.hypot(x - k.x, y - k.y) for x, y in move.path[:, 1:3]) > 1.0


def test_boxed_in_drill_last_hole_is_named(oracle):
    """Two staggered rows; the middle hole of the first is drilled last and only along its row: once
    its neighbours are piles no rig can back out of it, and the diagnosis says so (exit 3's reason)
    instead of a search that cannot succeed. (The rules bench, drill-last holes with a way out, is
    solved above.)"""
    ts = [Target(f"T{r}{c}", c * 17.0 + (8.5 if r else 0.0), r * 14.5, 15.0) for r in range(2) for c in range(3)]
    fence = ((-16.0, -16.0), (100.0, -16.0), (100.0, 40.0), (-16.0, 40.0))
    rigs = [Rig("R1", "pitviper-311", Pose.from_deg(78.0, 20.0, 270.0), Pose.from_deg(85.0, -2.0, 90.0))]
    inst = _custom("boxed", ts, rigs, fence, Rules(drill_last=("T01",), headings={"T01": (0.0, 180.0)}))
    res = solve_cp(inst, time_limit=30.0, oracle=oracle(inst))
    assert res.status == INFEASIBLE and res.plan is None
    assert any(d.startswith("hole T01: it must be drilled last") for d in res.diagnosis), res.diagnosis


def test_no_drill_last_hole_can_be_the_final_one_is_named(root):
    """The first corpus c11: drill-last T034 and T035 beside the fence's notch. Each can be left around the
    piles of the holes not drilled last, but the one drilled last of the two has the other's pile beside it
    too, and from neither can a rig reach its park pose in one word: with the motions through staging poses
    turned off the diagnosis names both (exit 3's reason)."""
    from dp3_cp.instance import load_instance
    from dp3_cp.motion.oracle import Oracle, OracleParams
    inst = load_instance(root / "tests" / "data" / "c11_final_hole_boxed_in.json")
    res = solve_cp(inst, time_limit=60.0, oracle=Oracle(inst, params=OracleParams(via_positions=0)))
    assert res.status == INFEASIBLE and res.plan is None
    assert any("T034, T035" in d and "park pose" in d for d in res.diagnosis), res.diagnosis


def test_the_boxed_in_final_hole_is_left_for_the_park_pose_through_a_staging_pose(oracle, root):
    """The same bench with the oracle as it is: the rig backs out of the last hole into the open, turns
    there and drives to its park pose (two words joined at a staging pose, docs/MOTION.md): a verified plan."""
    from dp3_cp.instance import load_instance
    inst = load_instance(root / "tests" / "data" / "c11_final_hole_boxed_in.json")
    orc = oracle(inst)
    res = solve_cp(inst, time_limit=60.0, oracle=orc, target_ttc_s=math.inf)  # (its first verified plan)
    assert res.status in (FEASIBLE, OPTIMAL) and res.plan is not None
    assert verify(inst, res.plan) == []
    assert all(r.moves()[-1].dest == "park" for r in res.plan.rigs)
    assert orc.counters.get("via", 0) >= 1  # some motion of the search went through a staging pose


def test_infeasible_bench_exits_3_naming_the_hole(capsys, root):
    code = dp3_main(["solve", str(root / "instances" / "tiny_infeasible.json"), "--time-limit", "5", "-q"])
    assert code == 3
    assert "T001" in capsys.readouterr().err


def test_infeasible_result_carries_the_reason(bench):
    res = solve_cp(bench("tiny_infeasible"), time_limit=5.0)
    assert res.status == INFEASIBLE and res.plan is None
    assert any("T001" in d for d in res.diagnosis)


def test_cli_writes_a_plan_that_verifies_and_refuses_to_overwrite(tmp_path, root, capsys):
    out = tmp_path / "plan.json"
    inst_path = str(root / "instances" / "tiny2_row.json")
    # --first: the run ends at its first verified plan, not at the limit
    assert dp3_main(["solve", inst_path, "--time-limit", "120", "--first", "-o", str(out), "-q"]) == 0
    from dp3_cp.instance import load_instance
    plan = load_plan(out)
    assert verify(load_instance(inst_path), plan) == [] and plan.solver["wall_s"] < 119.0
    assert dp3_main(["solve", inst_path, "--time-limit", "5", "-o", str(out), "-q"]) == 5
    assert dp3_main(["solve", inst_path, "--time-limit", "0", "-q"]) == 2


def _crossing() -> Instance:
    fence = ((-50.0, -50.0), (50.0, -50.0), (50.0, 50.0), (-50.0, 50.0))
    targets = [Target("T1", -18.0, 0.0, 15.0), Target("T2", 0.0, 18.0, 15.0)]
    rigs = [Rig("R1", "pitviper-311", Pose.from_deg(-35.0, 0.0, 0.0), Pose.from_deg(44.0, 0.0, 0.0)),
            Rig("R2", "pitviper-311", Pose.from_deg(0.0, 35.0, 270.0), Pose.from_deg(0.0, -44.0, 270.0))]
    return _custom("cross", targets, rigs, fence, Rules(forbid={"R1": frozenset({"T2"}), "R2": frozenset({"T1"})}))


def _construction_hint(inst: Instance, arcs) -> dict[str, int]:
    """Each rig: its one hole by the fastest start option, then the fastest park option from there."""
    hint: dict[str, int] = {}
    for rig, hole in (("R1", "T1"), ("R2", "T2")):
        into = min(arcs.start[rig][hole], key=lambda o: o.duration_u)
        out = min((o for o in arcs.park[rig][hole] if o.origin.heading == into.dest.heading),
                  key=lambda o: o.duration_u)
        hint.update({f"x_{rig}_start_{hole}": 1, f"x_{rig}_{hole}_park": 1, f"skip_{rig}_{hole}": 0,
                     f"o_{rig}_{into.name}": 1, f"o_{rig}_{out.name}": 1, f"h_{hole}_{into.dest.heading}": 1})
    return hint


def test_route_cuts_keep_every_meeting_pair_apart_and_the_construction_verifies_at_once(oracle):
    """With the construction pinned, route_cuts pairs every item of one rig with every item of the
    other whose geometry meets (checked by brute force), and the re-timed construction verifies on
    the first CP-SAT solve."""
    import shapely

    from dp3_cp.cp.arcs import build_arcs
    from dp3_cp.cp.conflicts import _route_items, route_cuts
    from dp3_cp.cp.lazy import run_lazy
    from dp3_cp.cp.model import build_model
    from dp3_cp.cp.space import build_space
    from dp3_cp.motion.api import Endpoint

    inst = _crossing()
    orc = oracle(inst)
    arcs = build_arcs(inst, orc)
    space = build_space(inst, orc, arcs)
    hint = _construction_hint(inst, arcs)
    pm = build_model(inst, arcs, space, fixed=hint)
    cuts = route_cuts(pm, orc, hint)

    def geom(rig, item):
        if item.kind == "move":
            return shapely.union_all(list(pm.option[(item.a, str(item.b))].transition.sweeps))
        if item.kind == "dwell":
            return orc.footprint(Endpoint.hole(item.a, int(item.b)), rig)
        return orc.footprint(Endpoint.start(rig) if item.kind == "start" else Endpoint.park(rig), rig)

    items = _route_items(pm, hint)
    assert sum(i.kind == "move" for i in items["R1"]) == 2  # exactly the pinned options
    cut_pairs = {frozenset((c.first, c.second)) for c in cuts}
    meeting = {frozenset((a, b)) for a in items["R1"] for b in items["R2"]
               if geom("R1", a).intersects(geom("R2", b)) and not (a.kind == b.kind == "dwell")}
    assert meeting, "the rigs' motions cross"
    assert cut_pairs == meeting
    for c in cuts:  # a piece window lies within its motion
        for item, w in ((c.first, c.first_window), (c.second, c.second_window)):
            if w is not None:
                assert 0 <= w[0] < w[1] <= pm.option[(item.a, str(item.b))].duration_u
    out = run_lazy(inst, orc, arcs, space, lower_bound_s=None, time_limit=20.0, workers=2, seed=0,
                   verify=verify, hint=hint, only=("construction",))
    assert out.best is not None and verify(inst, out.best.plan) == []
    assert out.iterations[0].verified and len(out.iterations) == 1
    assert len(out.cuts) == len(cuts)


def test_diagnose_confirms_a_pruned_reason_with_single_queries(bench, oracle):
    """A reason read off the tables (no motion away from the hole: here the park options removed,
    as pruning may) is dropped when a single oracle query finds a motion, which becomes an option."""
    from dp3_cp.cp.arcs import build_arcs
    from dp3_cp.cp.solve import diagnose
    from dp3_cp.cp.space import build_space

    inst = bench("tiny1")
    orc = oracle(inst)
    arcs = build_arcs(inst, orc)
    space = build_space(inst, orc, arcs)
    (tid,) = [t.id for t in inst.targets]
    rig = inst.rigs[0].id
    assert diagnose(inst, arcs, space, orc) == []
    arcs.park[rig].clear()
    for table in arcs.hole.values():
        for (i, j) in [k for k in table if k[0] == tid]:
            del table[(i, j)]
    reasons = diagnose(inst, arcs, space)
    assert any(tid in r and "leave it" in r for r in reasons)
    assert diagnose(inst, arcs, space, orc) == []
    assert arcs.park[rig].get(tid), "the confirmed motion became an option"


# --- fixed routes timed without CP-SAT (dp3_cp.cp.timing) ---------------------------------------

def _timing_routes(inst: Instance, arcs):
    """Each rig: its one hole by the fastest start option, then the fastest park option from there."""
    out = {}
    for rig, hole in (("R1", "T1"), ("R2", "T2")):
        into = min(arcs.start[rig][hole], key=lambda o: o.duration_u)
        park = min((o for o in arcs.park[rig][hole] if o.origin.heading == into.dest.heading),
                   key=lambda o: o.duration_u)
        out[rig] = ([hole], [into], park)
    return out


def test_crossing_routes_are_timed_apart_and_verify(oracle):
    """Two rigs whose paths cross: with no waits the plan has rig overlaps; the timed routes verify."""
    from dp3_cp.cp.arcs import build_arcs
    from dp3_cp.cp.serpentine import Serpentine
    from dp3_cp.cp.space import build_space
    from dp3_cp.cp.timing import time_routes
    from dp3_cp.realise import realise

    inst = _crossing()
    orc = oracle(inst)
    arcs = build_arcs(inst, orc)
    space = build_space(inst, orc, arcs)
    routes = _timing_routes(inst, arcs)
    tm = time_routes(inst, orc, arcs, space, routes)
    assert tm.schedules is not None and tm.pairs > 0, tm.cycle
    nowait = time_routes(inst, orc, arcs, space, routes)
    rz = realise(inst, orc, tm.schedules)
    assert rz.ok and verify(inst, rz.plan) == []
    assert rz.plan.ttc_s >= tm.nowait_ttc_s - 1e-6 and abs(rz.plan.ttc_s - tm.ttc_s) < 1e-3
    # the same routes back to back from 0 s (no decisions): the verifier sees the rigs meet
    snake = Serpentine({r: v[0] for r, v in routes.items()}, {r: v[1] for r, v in routes.items()},
                       {r: v[2] for r, v in routes.items()}, True)
    raw = realise(inst, orc, snake.schedules(inst))
    assert any(getattr(v, "rule", "") == "rig-overlap" for v in verify(inst, raw.plan))
    assert nowait.ttc_s == tm.ttc_s  # deterministic
