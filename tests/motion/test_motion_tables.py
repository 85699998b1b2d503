"""The table builder: batched exact planning of irregular benches, the batched candidate lists, the
progress hook, the cache of a jittered bench and tables cut short by a deadline."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dp3_cp.instance import Settings
from dp3_cp.motion.api import Endpoint
from dp3_cp.motion.oracle import Oracle, OracleParams
from dp3_cp.motion.planner import LocalPlanner, PlannerParams

PARAMS = OracleParams(start_holes=1, park_holes=1)


@pytest.fixture(scope="module")
def jittered(pv311, mh):
    """Two staggered rows of two holes, collars up to 1.5 m off the grid, four headings."""
    bench = replace(mh.make_bench(pv311, rows=2, per_row=2), settings=Settings(headings=4))
    rng = np.random.default_rng(11)
    targets = tuple(replace(t, x=t.x + float(rng.uniform(-1.5, 1.5)), y=t.y + float(rng.uniform(-1.5, 1.5)))
                    for t in bench.targets)
    return replace(bench, targets=targets, name="jit-test")


def test_jittered_table_is_exact_per_query_planning(jittered, pv311, mh, tmp_path):
    """Every heading pair of every arc: the table holds exactly what a query planned on its own, exactly
    (no rounded relative pose, same limits), gives, less the pairs far slower than their arc's best; the
    same table comes back from the disk cache."""
    calls = []
    o = Oracle(jittered, params=PARAMS, cache_dir=tmp_path, progress=lambda d, t: calls.append((d, t)))
    tab = o.table("R1")
    exact = Oracle(jittered, params=replace(PARAMS, relpose_step=0.0))
    model, p = exact.model_of("R1"), exact.params
    eps = {t.id: [e for e in exact.hole_endpoints(t.id) if exact.endpoint_ok(e, model)] for t in jittered.targets}
    arcs = exact.hole_arcs()
    assert len(arcs) >= 8
    found = 0
    for i, j in arcs:
        refs = {(a, b): exact._plan(model, a, b, frozenset(), p.table_max_tier, p.table_max_checks,
                                    p.table_exact_fallback) for a in eps[i] for b in eps[j]}
        ok = [r for r in refs.values() if r is not None]
        cap = min(r.duration_s for r in ok) + p.table_slack_s if ok else math.inf
        for key, ref in refs.items():
            got = tab.transitions.get(key)
            if ref is None or ref.duration_s > cap:
                assert got is None, key
                continue
            found += 1
            assert got is not None, key
            assert got.duration_s == pytest.approx(ref.duration_s, abs=1e-9)
            assert got.family == ref.family and got.touches == ref.touches and got.cusps == ref.cusps
            assert np.allclose(got.path, ref.path, atol=1e-9)
    assert found > 30
    # progress: told while building, counts never go back, the last call says all done
    assert calls and calls[-1][0] == calls[-1][1] > 0
    assert all(d1 <= d2 for (d1, _), (d2, _) in zip(calls, calls[1:]))
    # the disk cache gives the same table back
    back = Oracle(jittered, params=PARAMS, cache_dir=tmp_path).table("R1")
    assert back.stats["hole_part_from_disk"] == 1.0 and back.transitions.keys() == tab.transitions.keys()
    for k in list(tab.transitions)[::7]:
        t, u = tab.transitions[k], back.transitions[k]
        assert t.duration_s == u.duration_s and t.touches == u.touches and np.array_equal(t.path, u.path)


def test_batched_candidate_lists_are_the_single_ones(pv311):
    """tier_lists solves many goals in one call; each list is the one the goal gets on its own."""
    rng = np.random.default_rng(5)
    goals = [(float(rng.uniform(-30, 30)), float(rng.uniform(-30, 30)), float(rng.choice([0, math.pi / 2, -math.pi])))
             for _ in range(7)]
    for leave, tier in ((True, 1), (True, 2), (False, 1)):
        batch = LocalPlanner(pv311, PlannerParams()).tier_lists(goals, leave, tier)
        single = LocalPlanner(pv311, PlannerParams())
        for goal, lst in zip(goals, batch):
            a, b = lst.all(), single.candidates(goal, leave, tier)
            assert [(c.family, c.cusps) for c in a] == [(c.family, c.cusps) for c in b]
            assert np.allclose([c.duration_s for c in a], [c.duration_s for c in b], rtol=0, atol=1e-9)
            assert all(len(c.segments) == len(d.segments) for c, d in zip(a, b))


def test_progress_of_a_regular_bench_and_no_hook(pv311, mh):
    """A regular bench (its repeated poses answered in groups) tells its progress too; without a hook the
    oracle builds the same table."""
    bench = replace(mh.make_bench(pv311, rows=1, per_row=2), settings=Settings(headings=4))
    calls = []
    tab = Oracle(bench, params=PARAMS, progress=lambda d, t: calls.append((d, t))).table("R1")
    plain = Oracle(bench, params=PARAMS).table("R1")
    assert calls[-1][0] == calls[-1][1] >= len([k for k in tab.transitions if k[0].is_hole])
    assert plain.transitions.keys() == tab.transitions.keys()
    assert (Endpoint.start("R1"), Endpoint.park("R1")) in tab.transitions or \
        any(k[0].kind == "start" for k in tab.transitions)


def test_tables_on_two_processes_are_those_of_one(pv311, mh, monkeypatch):
    """``workers=2``: the exact queries of a jittered bench, the grouped ones of its regular part and the
    start and park legs answered in two forked processes give the very tables of one process, and
    the progress hook still ends at all done."""
    import dp3_cp.motion.tables as tables
    monkeypatch.setattr(tables, "MIN_FAN_OUT", 8)  # a small bench still fans out
    bench = replace(mh.make_bench(pv311, rows=2, per_row=4), settings=Settings(headings=4), name="fan-test")
    bench = replace(bench, targets=tuple(  # two holes off the grid: grouped and single queries both
        replace(t, x=t.x + 0.37 * (k % 2 or -1), y=t.y + 0.23) if k in (0, 5) else t
        for k, t in enumerate(bench.targets)))
    fanned = []
    real = tables.TableBuilder._fan_out

    def spy(self, model, jobs, stop=False):
        done = real(self, model, jobs, stop)
        fanned.extend((kind, done) for kind, queries in jobs if queries)
        return done
    monkeypatch.setattr(tables.TableBuilder, "_fan_out", spy)
    calls = []
    two = Oracle(bench, params=PARAMS, workers=2, progress=lambda d, t: calls.append((d, t))).table("R1")
    assert {k for k, done in fanned if done} == {"holes", "groups", "legs"}
    fanned.clear()
    one = Oracle(bench, params=PARAMS).table("R1")
    assert not any(done for _, done in fanned)
    assert two.transitions.keys() == one.transitions.keys() and len(one.transitions) > 30
    for k, t in one.transitions.items():
        u = two.transitions[k]
        assert u.duration_s == t.duration_s and u.touches == t.touches and np.array_equal(u.path, t.path)
    assert calls[-1][0] == calls[-1][1] > 0


def test_table_cut_by_its_deadline_holds_answers_only_and_resumes_from_the_cache(pv311, mh, monkeypatch, tmp_path):
    """The deadline passes after the first round (same heading at both holes, each among the other's
    nearest): the cut table holds only motions of that round, counts the rest as unanswered, and from
    the cache the next build answers the rest and gives the very table of an uncut build."""
    import time

    import dp3_cp.motion.tables as tables
    bench = replace(mh.make_bench(pv311, rows=2, per_row=3), settings=Settings(headings=4), name="cut-test")
    real = tables._answer
    cut = Oracle(bench, params=replace(PARAMS, min_arcs=2, radius_factor=1.5), cache_dir=tmp_path)
    arcs = cut.hole_arcs()
    rank = cut._round_of(arcs)
    near = {(i, j) for i, j in arcs if rank((Endpoint.hole(i, 0), Endpoint.hole(j, 0))) == 0}
    assert near and len(near) < len(arcs)  # the diagonals are farther than each hole's two nearest
    assert {rank((Endpoint.hole(i, 0), Endpoint.hole(j, h))) for i, j in arcs for h in range(4)} == {0, 2, 4, 3, 5, 7}

    def late_after_first_round(o, kind, model, chunk):
        if kind != "legs" and rank(chunk[0] if kind == "holes" else chunk[0][0]) > 0:
            o.table_deadline = time.monotonic() - 1.0  # it passes as the second round would start
            return chunk
        return real(o, kind, model, chunk)
    monkeypatch.setattr(tables, "_answer", late_after_first_round)
    cut.table_deadline = time.monotonic() + 3600.0
    part = cut.table("R1")
    monkeypatch.setattr(tables, "_answer", real)
    holes = {k: t for k, t in part.transitions.items() if k[0].is_hole and k[1].is_hole}
    assert holes and all(a.heading == b.heading for a, b in holes)  # (a far pair may share a near one's group)
    uncut = Oracle(bench, params=cut.params)
    full = uncut.table("R1")
    first = {k for k in full.transitions if k[0].is_hole and k[1].is_hole and rank(k) == 0}
    assert first and first <= holes.keys()
    later = [k for k in full.transitions if k[0].is_hole and k[1].is_hole and k not in holes]
    assert later and 0 < len(later) <= cut.unanswered() == part.stats["unanswered"]
    resumed = Oracle(bench, params=cut.params, cache_dir=tmp_path)
    again = resumed.table("R1")
    assert resumed.unanswered() == 0 and again.stats["hole_part_from_disk"] == 0.0
    assert again.transitions.keys() == full.transitions.keys()
    for k, t in full.transitions.items():
        assert again.transitions[k].duration_s == t.duration_s
    assert resumed.counters["queries"] < uncut.counters["queries"]  # the first round was not asked again
