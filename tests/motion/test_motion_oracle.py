"""The transition oracle on purpose-built benches: manoeuvres, rules, piles, failures, tables."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings, strategies as st

from dp3_cp.geometry import footprint
from dp3_cp.motion.api import Endpoint, MotionOracle
from dp3_cp.motion.oracle import Oracle, OracleParams


@pytest.fixture(scope="module")
def open_bench(pv311, mh):
    return mh.make_bench(pv311, rows=2, per_row=3)


@pytest.fixture(scope="module")
def open_oracle(open_bench):
    return Oracle(open_bench)


def _check(tr, oracle, mh, model):
    """Every rule a transition must keep, checked independently of the planner's own code."""
    o, d = oracle.pose(tr.origin), oracle.pose(tr.dest)
    p = tr.path
    assert np.allclose(p[0, 1:4], [o.x, o.y, o.heading], atol=1e-9)
    assert p[-1, 1] == d.x and p[-1, 2] == d.y
    assert abs((p[-1, 3] - d.heading + math.pi) % (2 * math.pi) - math.pi) < 1e-9
    assert mh.path_rule_problems(p, model, tr.origin.is_hole) == []
    assert abs(p[-1, 0] - tr.duration_s) < 1e-6 and p[0, 0] == 0.0
    assert mh.footprints_inside(p, oracle.instance, model)
    pr = model.pile_radius
    for t in oracle.instance.targets:
        dmin = mh.min_pile_distance(p, model, t.x, t.y)
        if t.id in tr.avoided:
            assert dmin >= pr
        if t.id not in (tr.origin.ref, tr.dest.ref):
            assert (t.id in tr.touches) == (dmin < pr + oracle.params.margin - 1e-9) or \
                abs(dmin - pr - oracle.params.margin) < 1e-6
    if tr.origin.is_hole:  # rule 18: clear of the origin pile once the straight back-out ends
        t = oracle.instance.target(tr.origin.ref)
        moved = np.hypot(p[:, 1] - p[0, 1], p[:, 2] - p[0, 2])
        turned = np.abs(p[:, 3] - p[0, 3]) > math.radians(2.0)
        after = np.flatnonzero((p[:, 4] != -1) | turned)
        if len(after):
            assert mh.min_pile_distance(p[after[0]:], model, t.x, t.y) >= pr
        assert moved.max() > 0
    # sweeps cover the footprints in their time windows
    polys = np.array(tr.sweeps, dtype=object)
    for row in p[:: max(1, len(p) // 25)]:
        fp = footprint(type(o)(row[1], row[2], row[3]), model)
        inside = (tr.sweep_times[:, 0] <= row[0] + 1e-9) & (row[0] <= tr.sweep_times[:, 1] + 1e-9)
        assert inside.any()
        assert any(poly.buffer(1e-6).contains(fp) for poly in polys[inside])


def test_oracle_satisfies_protocol(open_oracle):
    assert isinstance(open_oracle, Oracle)
    proto: MotionOracle = open_oracle  # structural: the protocol's four methods exist
    for name in ("pose", "footprint", "transition", "table"):
        assert callable(getattr(proto, name))


def test_pose_and_footprint(open_oracle, open_bench, pv311):
    e = Endpoint.hole("T01", 2)
    p = open_oracle.pose(e)
    assert (p.x, p.y) == (16.0, 0.0) and abs(p.heading - math.pi / 2) < 1e-12
    assert open_oracle.footprint(e, "R1").equals(footprint(p, pv311))
    assert open_oracle.pose(Endpoint.start("R1")) == open_bench.rig("R1").start
    assert open_oracle.pose(Endpoint.park("R1")) == open_bench.rig("R1").park


def test_backing_straight_into_the_next_hole_of_a_row(open_oracle, mh, pv311):
    tr = open_oracle.transition("R1", Endpoint.hole("T01", 0), Endpoint.hole("T00", 0))
    assert tr is not None and tr.cusps == 0 and tr.family == "back+sls-R"
    assert np.all(tr.path[:, 4] == -1) and np.allclose(tr.path[:, 3], 0.0) and np.allclose(tr.path[:, 2], 0.0)
    assert abs(tr.duration_s - 16.0 / pv311.reverse_speed) < 1e-9
    assert tr.touches == frozenset()
    _check(tr, open_oracle, mh, pv311)


def test_backing_out_then_forward_to_another_row(open_oracle, mh, pv311):
    tr = open_oracle.transition("R1", Endpoint.hole("T01", 0), Endpoint.hole("T11", 0))
    assert tr is not None and tr.cusps == 1
    assert (tr.path[:, 4] == 1).any() and tr.path[0, 4] == -1
    _check(tr, open_oracle, mh, pv311)


def test_lane_change_from_start(pv311, mh):
    bench = mh.make_bench(pv311, rows=1, per_row=2)
    rig = bench.rigs[0]
    from dataclasses import replace
    from dp3_cp.instance import Pose
    rig2 = replace(rig, start=Pose(20.0, 5.0, math.pi))
    bench = replace(bench, rigs=(rig2,))
    o = Oracle(bench)
    tr = o.transition("R1", Endpoint.start("R1"), Endpoint.hole("T00", 4))  # 20 m ahead, 5 m aside
    assert tr is not None and tr.cusps == 0 and tr.family == "sls-F"
    _check(tr, o, mh, pv311)


def test_turning_around_at_a_row_end_near_the_fence(pv311, mh):
    bench = mh.make_bench(pv311, rows=2, per_row=3, margins=(16.0, 40.0, 17.0, 17.0))
    o = Oracle(bench)
    # facing the fence (16 m away) on the first hole of a row, turn to face along the next row
    tr = o.transition("R1", Endpoint.hole("T00", 4), Endpoint.hole("T10", 0))
    assert tr is not None and tr.cusps >= 2
    _check(tr, o, mh, pv311)


def test_reaching_park(open_oracle, mh, pv311):
    tr = open_oracle.transition("R1", Endpoint.hole("T02", 0), Endpoint.park("R1"))
    assert tr is not None
    _check(tr, open_oracle, mh, pv311)
    tr = open_oracle.transition("R1", Endpoint.start("R1"), Endpoint.park("R1"))
    assert tr is not None
    _check(tr, open_oracle, mh, pv311)


def test_replanning_around_piles(open_oracle, mh, pv311):
    base = open_oracle.transition("R1", Endpoint.hole("T01", 0), Endpoint.hole("T11", 4))
    assert base.touches, "the fastest motion crosses a hole of the bench"
    piles = frozenset(base.touches)
    tr = open_oracle.transition("R1", Endpoint.hole("T01", 0), Endpoint.hole("T11", 4), piles)
    if tr is not None:
        assert tr.avoided == piles and not (tr.touches & piles)
        assert tr.duration_s >= base.duration_s - 1e-9
        _check(tr, open_oracle, mh, pv311)
    untouched = frozenset({"T12"}) - base.touches
    same = open_oracle.transition("R1", Endpoint.hole("T01", 0), Endpoint.hole("T11", 4), untouched)
    assert same.duration_s == base.duration_s and same.avoided == untouched


def test_a_hole_boxed_in_by_piles_fails_cleanly(pv311):
    from dp3_cp.instance import Instance, Pose, Rig, Settings, Target
    ring = [Target(f"P{k}", 9.0 * math.cos(k * math.pi / 6), 9.0 * math.sin(k * math.pi / 6), 15.0)
            for k in range(12)]
    far = Target("F", 60.0, 0.0, 15.0)
    targets = (Target("C", 0.0, 0.0, 15.0), *ring, far)
    rig = Rig("R1", pv311.name, Pose(60.0, 30.0, 0.0), Pose(60.0, -30.0, 0.0))
    inst = Instance("boxed", ((-60, -60), (100, -60), (100, 60), (-60, 60)), targets, (rig,), {pv311.name: pv311},
                    Settings())
    o = Oracle(inst)
    piles = frozenset(t.id for t in ring)
    assert o.transition("R1", Endpoint.hole("C", 0), Endpoint.hole("F", 0)) is not None
    assert o.transition("R1", Endpoint.hole("C", 0), Endpoint.hole("F", 0), piles) is None


@settings(max_examples=12, deadline=None)
@given(i=st.integers(0, 5), j=st.integers(0, 5), a=st.integers(0, 7), b=st.integers(0, 7))
def test_random_transitions_keep_every_rule(open_oracle, mh, pv311, i, j, a, b):
    ids = [t.id for t in open_oracle.instance.targets]
    if i == j:
        return
    tr = open_oracle.transition("R1", Endpoint.hole(ids[i], a), Endpoint.hole(ids[j], b))
    if tr is not None:
        _check(tr, open_oracle, mh, pv311)


def test_table_of_a_tiny_bench_and_its_disk_cache(pv311, mh, tmp_path):
    bench = mh.make_bench(pv311, rows=1, per_row=2)
    o = Oracle(bench, cache_dir=tmp_path, params=OracleParams(start_holes=2, park_holes=2))
    tab = o.table("R1")
    arcs = {(k[0].ref, k[1].ref) for k in tab.transitions if k[0].is_hole and k[1].is_hole}
    assert arcs == {("T00", "T01"), ("T01", "T00")}
    assert (Endpoint.hole("T01", 0), Endpoint.hole("T00", 0)) in tab.transitions
    assert any(k[0].kind == "start" for k in tab.transitions) and any(k[1].kind == "park" for k in tab.transitions)
    assert set(tab.dwell_touches) == {Endpoint.hole(t, k) for t in ("T00", "T01") for k in range(8)}
    assert tab.stats["feasible"] > 0 and tab.stats["hole_part_from_disk"] == 0.0
    assert list(tmp_path.glob("*.npz"))
    o2 = Oracle(bench, cache_dir=tmp_path, params=OracleParams(start_holes=2, park_holes=2))
    tab2 = o2.table("R1")
    assert tab2.stats["hole_part_from_disk"] == 1.0
    assert tab2.transitions.keys() == tab.transitions.keys()
    # a table read back holds words, not paths: nothing is sampled before a caller reads it
    assert not any({"path", "sweeps", "sweep_times"} & set(t.__dict__) for t in tab2.transitions.values())
    for k, t in tab.transitions.items():
        u = tab2.transitions[k]
        assert np.array_equal(t.path, u.path) and t.touches == u.touches and t.duration_s == u.duration_s
        assert all(p.equals(q) for p, q in zip(t.sweeps, u.sweeps)) and np.array_equal(t.sweep_times, u.sweep_times)
    assert tab2.dwell_touches == tab.dwell_touches
    # a file of another layout under the same name is ignored and rebuilt, never misread
    from dp3_cp.motion import store
    f = store.part_file(o, o.model_of("R1"))
    np.savez(f, meta=np.array('{"endpoints": [[1, 2]], "families": [], "stats": {}, "dwell": []}'))
    assert store.load_hole_part(o, o.model_of("R1")) is None  # so table() rebuilds it


def test_table_answers_repeated_poses_together_as_single_queries_would(pv311, mh):
    """The table answers the queries of a repeated relative pose in one batch; each answer is the
    one a query on its own (same limits) gives, and keeps every rule."""
    from dataclasses import replace
    from dp3_cp.instance import Settings
    bench = replace(mh.make_bench(pv311, rows=2, per_row=3), settings=Settings(headings=4))
    o = Oracle(bench, params=OracleParams(start_holes=1, park_holes=1))
    tab = o.table("R1")
    assert o._repeated and o.counters["checks"] > 0
    single = Oracle(bench, params=OracleParams(start_holes=1, park_holes=1))
    single._repeated = set(o._repeated)  # planned exactly, as the table plans them
    p, model = single.params, single.model_of("R1")
    holes = [k for k in tab.transitions if k[0].is_hole and k[1].is_hole]
    assert len(holes) > 100
    for k in holes[::6]:
        t = tab.transitions[k]
        u = single._plan(model, k[0], k[1], frozenset(), p.table_max_tier, p.table_max_checks,
                         p.table_exact_fallback)
        assert u is not None and u.family == t.family and u.touches == t.touches
        assert abs(u.duration_s - t.duration_s) < 1e-6 and np.allclose(u.path, t.path, atol=1e-6)
    for k in holes[::25]:
        _check(tab.transitions[k], o, mh, pv311)


def test_jittered_bench_answers_from_rounded_relative_poses(pv311, mh):
    """Holes off the regular grid: candidates of the rounded relative pose, re-solved exactly."""
    from dataclasses import replace
    bench = mh.make_bench(pv311, rows=2, per_row=3)
    rng = np.random.default_rng(3)
    jittered = tuple(replace(t, x=t.x + float(rng.uniform(-0.6, 0.6)), y=t.y + float(rng.uniform(-0.6, 0.6)))
                     for t in bench.targets)
    bench = replace(bench, targets=jittered)
    o = Oracle(bench)
    exact = Oracle(bench, params=OracleParams(relpose_step=0.0))
    found = 0
    for (a, ka), (b, kb) in [(("T01", 0), ("T00", 0)), (("T01", 0), ("T11", 0)), (("T02", 4), ("T12", 2)),
                             (("T10", 0), ("T01", 6)), (("T12", 4), ("T11", 4))]:
        tr = o.transition("R1", Endpoint.hole(a, ka), Endpoint.hole(b, kb))
        ref = exact.transition("R1", Endpoint.hole(a, ka), Endpoint.hole(b, kb))
        assert (tr is None) == (ref is None)
        if tr is not None:
            found += 1
            _check(tr, o, mh, pv311)
            assert tr.duration_s <= ref.duration_s * 1.5 + 30.0
    assert found >= 3


@pytest.mark.parametrize("model_file", ["pitviper-311.json", "smartroc-d65.json"])
def test_quick_origin_pile_test_rejects_only_what_sampling_rejects(model_file, mh):
    """The screen looks at a few exact sample poses instead of sampling the word (one word at a time, and
    every word of a tier list at once), and at the samples of each manoeuvre prefix (sampled once for every
    word made of it): every word it rejects fails the sampled origin-pile test too, every word the key poses
    reject it rejects, every word whose prefix's own samples come onto the pile it rejects, and it catches
    most of the words that fail (small rigs: most of those failures lie on the turn after the back-out)."""
    from dp3_cp.instance import load_rig_model
    from dp3_cp.motion import path as pth, screen
    model = load_rig_model(Path(__file__).resolve().parents[2] / "models" / model_file)
    o = Oracle(mh.make_bench(model, rows=2, per_row=3, name=f"screen-{model.name}"))
    step = o.params.step
    planner, touch = o.planner(model), model.pile_radius + o.params.margin
    failing = caught = on_prefix = 0
    for goal in [(-16.0, 0.0, 0.0), (-8.0, 14.0, 0.0), (8.0, 14.0, math.pi), (-8.0, -14.0, math.pi / 2),
                 (16.0, 0.0, math.pi), (0.0, 28.0, -math.pi / 4), (-6.0, 5.2, 0.0), (3.0, 5.2, math.pi)]:
        for tier in (1, 2):
            scr = o._tier_screen(model, planner._tier_list(goal, True, tier), True)
            for cand in planner.candidates(goal, True, tier)[:25]:
                path, seg_of = pth.sample(cand.segments, model, step)
                past = seg_of >= cand.exempt_segments
                clear = mh.min_pile_distance(path[int(np.argmax(past)):], model, 0.0, 0.0) >= touch - 1e-9
                pre = past & (seg_of < len(pth.clean(cand.prefix)))
                prefix_fails = pre.any() and mh.min_pile_distance(path[pre], model, 0.0, 0.0) < touch - 1e-9
                keys = screen.origin_blocked(cand.segments, cand.exempt_segments, model, touch, step)
                rejected = bool(scr.origin[cand.sol_index])
                assert not (rejected and clear), (goal, cand.family)
                assert rejected or not keys, (goal, cand.family)
                assert rejected or not prefix_fails, (goal, cand.family)
                failing += not clear
                caught += rejected
                on_prefix += prefix_fails and not keys
    assert failing > 20 and caught >= 0.6 * failing
    if model.name == "smartroc-d65":
        assert on_prefix > 0  # words the key poses alone would have let through to the sampling


def test_prefix_pile_screen_rejects_only_words_whose_samples_meet_a_pile(pv311, mh):
    """Around piles, a word whose manoeuvre prefix meets a pile is not sampled: every word the prefix
    screen rejects at an origin fails the sampled pile test there (its placed samples come within the
    touch distance of a pile avoided), and it catches some; the oracle's answers around piles are those
    of the full test, candidate by candidate."""
    from dp3_cp.instance import Pose
    from dp3_cp.motion.lazy import to_world

    bench = mh.make_bench(pv311, rows=3, per_row=4)
    o = Oracle(bench)
    world, planner = o.world(pv311), o.planner(pv311)
    every = np.arange(len(bench.targets))
    rejected = failing = 0
    for t in bench.targets[::2]:
        for e in o.hole_endpoints(t.id)[::2]:
            p = o.pose(e)
            avoid = every[[u.id != t.id for u in bench.targets]]
            for goal in [(-16.0, 0.0, 0.0), (8.0, 14.0, math.pi), (-8.0, -14.0, math.pi / 2)]:
                lst = planner._tier_list(goal, True, 1)
                scr = o._tier_screen(pv311, lst, True)
                met = scr.pre.piles_met(world, p, avoid)
                g = Pose(p.x + math.cos(p.heading) * goal[0] - math.sin(p.heading) * goal[1],
                         p.y + math.sin(p.heading) * goal[0] + math.cos(p.heading) * goal[1], p.heading + goal[2])
                for cand in planner.candidates(goal, True, 1)[:20]:
                    wp = to_world(o._sample_local(pv311, goal, False, cand, o.params.step).path, p, g)
                    fails = bool(world.hole_distances(wp, avoid).min() < world.touch_dist)
                    screened = bool(met[lst.pk[cand.sol_index]])
                    assert fails or not screened, (t.id, e.heading, goal, cand.family)
                    rejected += screened
                    failing += fails
    assert rejected > 20 and failing > rejected


def _corpus(name: str):
    """A bench of the corpus in the repository."""
    from dp3_cp.instance import load_instance
    return load_instance(Path(__file__).resolve().parents[2] / "instances" / "corpus" / name)


def _nearest(targets, a, n: int) -> list:
    """The ``n`` targets nearest to target ``a`` (not ``a``), nearest first."""
    return sorted(targets, key=lambda t: math.hypot(t.x - a.x, t.y - a.y))[1:n + 1]


def test_queries_around_piles_answer_as_without_the_prefix_screen(monkeypatch):
    """On an irregular bench (off the rounded poses' grid: the re-solved candidates' branch, then the exact
    one), queries around piles give the very answers they give with the prefix screen off."""
    from dp3_cp.motion import screen

    inst = _corpus("c24_random_26h2r.json")
    rig = inst.rigs[0].id
    ts = inst.targets
    queries = []
    for a in ts[:8]:
        near = _nearest(ts, a, 5)
        piles = frozenset(t.id for t in near[2:])
        for b in near[:2]:
            for ha in (0, 3):
                queries.append((Endpoint.hole(a.id, ha), Endpoint.hole(b.id, (ha + 4) % 8), piles))

    def answers():
        o = Oracle(inst)
        out = []
        for a, b, piles in queries:
            tr = o.one_word(rig, a, b, piles)
            out.append(None if tr is None else (round(tr.duration_s, 9), tr.family, tr.cusps))
        return out, o.counters["checks"]

    screened, few = answers()
    monkeypatch.setattr(screen.PrefixKeys, "piles_met", lambda self, world, o, holes: np.zeros(self.n, bool))
    plain, many = answers()
    assert screened == plain
    assert sum(x is not None for x in plain) >= 5 and few < many  # answers found, and words left unsampled


def test_prefix_pile_test_finds_what_every_sample_against_every_hole_finds(pv311, mh):
    """The prefix pile test measures only the (sample, hole) pairs its STRtree of footprint centres pairs
    up; its answer is that of every prefix sample measured against every hole, at origins all over the
    bench, for a Pit Viper and a small rig."""
    from dp3_cp.instance import Pose
    from dp3_cp.motion import screen

    small = _corpus("c54_small_rigs_43h2r.json")
    rng = np.random.default_rng(5)
    met_any = 0
    for bench in (mh.make_bench(pv311, rows=3, per_row=4), small):
        model = bench.model_of(bench.rigs[0].id)
        o = Oracle(bench)
        world, planner = o.world(model), o.planner(model)
        for tier in (1, 2):
            pk = screen.prefix_keys(planner._tier_list((9.0, 4.0, 1.0), True, tier), model, o.params.step)
            for _ in range(40):
                t = bench.targets[int(rng.integers(len(bench.targets)))]
                p = Pose(t.x + rng.uniform(-2, 2), t.y + rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi))
                holes = np.sort(rng.choice(len(bench.targets), size=len(bench.targets) // 2, replace=False))
                c, s = math.cos(p.heading), math.sin(p.heading)
                lx, ly = pk.samples[:, 0], pk.samples[:, 1]
                path = np.column_stack([np.zeros(len(lx)), p.x + c * lx - s * ly, p.y + s * lx + c * ly,
                                        p.heading + pk.samples[:, 2]])
                every = np.zeros(pk.n, bool)
                every[np.unique(pk.sample_owner[world.hole_distances(path, holes).min(axis=1) < world.touch_dist])] = True
                met = pk.piles_met(world, p, holes)
                assert (met == every).all()
                met_any += int(met.any() and not met.all())
    assert met_any > 10  # origins where some prefixes meet a pile and others do not


def test_a_query_whose_end_stands_on_a_pile_avoided_fails_at_once(monkeypatch):
    """Every word starts at its origin pose and ends at its destination's, so a query around piles whose
    origin or destination footprint touches one of them has no answer: the oracle says so without
    sampling a word, and gives the answers of the full search to every query."""
    inst = _corpus("c54_small_rigs_43h2r.json")
    rig = inst.rigs[0].id
    ts = inst.targets
    queries = []
    for a in ts[:8]:
        near = _nearest(ts, a, 6)
        for b in near[:3]:
            for ha in range(0, 8, 3):
                for hb in range(0, 8, 3):
                    queries.append((Endpoint.hole(a.id, ha), Endpoint.hole(b.id, hb), frozenset(t.id for t in near[3:])))

    def answers():
        o = Oracle(inst)
        model, out, stood, sampled = o.model_of(rig), [], 0, 0
        for a, b, piles in queries:
            o.one_word(rig, a, b)  # the query with no piles first: the one around them starts from it
            before = o.counters["local_paths"]
            tr = o.one_word(rig, a, b, piles)
            out.append(None if tr is None else (round(tr.duration_s, 9), tr.family, tr.cusps))
            p, q = o.pose(a), o.pose(b)
            world = o.world(model)
            if (world.dwell_touches(p.x, p.y, p.heading, a.ref) | world.dwell_touches(q.x, q.y, q.heading, b.ref)) & piles:
                stood += 1
                sampled += o.counters["local_paths"] - before
        return out, stood, sampled

    quick, stood, sampled_quick = answers()
    monkeypatch.setattr(Oracle, "dwell_touches", lambda self, endpoint, model: frozenset())
    full, _, sampled_full = answers()
    assert quick == full
    assert sum(x is not None for x in full) >= 5 and stood >= 5
    assert sampled_full > 0 and sampled_quick == 0


def test_spiral_points_at_agree_with_the_sampling():
    from dp3_cp.motion import spiral
    for alpha, length in [(0.0, 5.0), (1.3, 14.0), (-3.9, 25.0)]:
        s = np.linspace(0.25, length, 17)
        x, y, _ = spiral.sample(alpha, length, s)
        px, py = spiral.points_at(np.full(17, alpha), np.full(17, length), s)
        assert np.abs(px - x).max() < 1e-9 and np.abs(py - y).max() < 1e-9


def test_quick_world_test_rejects_only_what_the_full_test_rejects(pv311, mh):
    """The screen tests a word's key samples placed at origins without sampling it: every origin it
    rejects is one where the sampled path leaves the fence, and it catches some of them (one word at many
    origins, and every word of a tier list at one origin, agree)."""
    from dp3_cp.motion.lazy import to_world
    from dp3_cp.geometry import footprint_polygons, wrap_angle
    from dp3_cp.instance import Pose
    bench = mh.make_bench(pv311, rows=2, per_row=3, margins=(12.0, 14.0, 12.0, 12.0))
    o, fence = Oracle(bench), bench.geofence_polygon()
    world, planner = o.world(pv311), o.planner(pv311)
    origins = [o.pose(e) for t in bench.targets for e in o.hole_endpoints(t.id)[::3]]
    ox, oy, oh = (np.array([getattr(p, f) for p in origins]) for f in ("x", "y", "heading"))
    bad = caught = 0
    for goal in [(-16.0, 0.0, 0.0), (8.0, 14.0, math.pi), (-8.0, -14.0, math.pi / 2)]:
        scr = o._tier_screen(pv311, planner._tier_list(goal, True, 1), True)
        for cand in planner.candidates(goal, True, 1)[:15]:
            quick = scr.world_blocked_many(world, cand.sol_index, ox, oy, oh)
            assert all(bool(scr.world_blocked(world, p.x, p.y, p.heading)[cand.sol_index]) == bool(quick[r])
                       for r, p in enumerate(origins))
            local = o._sample_local(pv311, goal, False, cand, o.params.step).path
            for r, p in enumerate(origins):
                g = Pose(*(np.array([p.x, p.y]) + [math.cos(p.heading) * goal[0] - math.sin(p.heading) * goal[1],
                                                  math.sin(p.heading) * goal[0] + math.cos(p.heading) * goal[1]]),
                         wrap_angle(p.heading + goal[2]))
                wp = to_world(local, p, g)
                full_ok = bool(fence.contains(footprint_polygons(wp[:, 1], wp[:, 2], wp[:, 3], pv311,
                                                                 o.params.margin)).all())
                assert not (quick[r] and full_ok), (goal, cand.family, r)
                bad += not full_ok
                caught += bool(quick[r])
    assert bad > 20 and caught >= 0.3 * bad
