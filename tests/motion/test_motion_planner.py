"""The local planner: candidate words end exactly at the goal and keep the rules of RULES.md."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import given, settings, strategies as st

from dp3_cp.motion import path as pth
from dp3_cp.motion.planner import LocalPlanner


def _model(pv311, radius, length, vf, vr):
    return dataclasses.replace(pv311, name=f"m{radius:.2f}-{length:.2f}", min_turn_radius=radius, length=length,
                               max_speed=vf, reverse_speed=vr)


@settings(max_examples=30, deadline=None)
@given(x=st.floats(-35, 35), y=st.floats(-35, 35), h=st.floats(-math.pi, math.pi), leave=st.booleans(),
       radius=st.floats(6.0, 12.0), length=st.floats(10.0, 16.0), vf=st.floats(0.5, 1.2), vr=st.floats(0.3, 0.8))
def test_candidates_end_at_goal_and_keep_the_path_rules(pv311, mh, x, y, h, leave, radius, length, vf, vr):
    model = _model(pv311, radius, length, vf, vr)
    planner = LocalPlanner(model)
    goal = (x, y, h)
    cands = planner.candidates(goal, leave, 1) or planner.candidates(goal, leave, 2)
    if math.hypot(x, y) > 3.0:
        assert cands, "open ground: some word must exist"
    for c in cands[:3]:
        ex, ey, eh = pth.end_pose(c.segments)
        assert math.hypot(ex - x, ey - y) < 1e-6
        assert abs((eh - h + math.pi) % (2 * math.pi) - math.pi) < 1e-6
        path, _ = pth.sample(c.segments, model, 0.25)  # not snapped: the integrated end itself
        assert math.hypot(path[-1, 1] - x, path[-1, 2] - y) < 1e-4
        assert mh.path_rule_problems(path, model, leave) == []
        assert abs(path[-1, 0] - c.duration_s) < 1e-6
        assert c.cusps == int(np.sum(np.diff(path[:, 4]) != 0))
        if leave:
            assert c.segments[0].gear == -1 and c.segments[0].alpha == 0.0
            assert c.segments[0].length >= model.bit_to_front + model.pile_radius
        for seg in c.segments:  # curvature bound of every spiral
            if seg.alpha:
                assert 1.5 * abs(seg.alpha) / seg.length <= model.max_curvature * (1 + 1e-9)


def test_candidates_are_sorted_and_deterministic(pv311):
    a = LocalPlanner(pv311).candidates((-8.0, 14.0, math.pi), True, 1)
    b = LocalPlanner(pv311).candidates((-8.0, 14.0, math.pi), True, 1)
    assert a == b and a
    d = [c.duration_s for c in a]
    assert d == sorted(d)


def test_straight_reverse_into_the_next_hole_of_a_row(pv311):
    best = LocalPlanner(pv311).candidates((-16.0, 0.0, 0.0), True, 1)[0]
    assert best.cusps == 0 and best.family == "back+sls-R"
    assert all(s.alpha == 0.0 and s.gear == -1 for s in best.segments)
    assert abs(best.duration_s - 16.0 / pv311.reverse_speed) < 1e-9


def test_lane_change_forward(pv311):
    best = LocalPlanner(pv311).candidates((24.0, 4.0, 0.0), False, 1)[0]
    assert best.family == "sls-F" and best.cusps == 0
    alphas = [s.alpha for s in best.segments if s.alpha]
    assert len(alphas) == 2 and alphas[0] == -alphas[1] and alphas[0] > 0


def test_candidates_built_on_demand_are_the_full_lists_first_ones(pv311):
    """iter_candidates builds a tier's list only as far as it is read: the same candidates, in the
    same order, as the full list (read first, partly, or after)."""
    for goal, leave in [((-16.0, 0.0, 0.0), True), ((-8.0, 14.0, math.pi), True), ((24.0, 4.0, 0.3), False),
                        ((5.0, -20.0, -2.0), True)]:
        for tier in (1, 2):
            full = LocalPlanner(pv311).candidates(goal, leave, tier)
            lazy = LocalPlanner(pv311)
            first = list(lazy.iter_candidates(goal, leave, tier, 3))
            assert len(lazy._tier_list(goal, leave, tier).built) < len(full)  # built only as far as needed
            assert first == full[:3]
            assert list(lazy.iter_candidates(goal, leave, tier, 100)) == full == lazy.candidates(goal, leave, tier)


def test_duplicate_paths_dropped_as_when_every_word_is_compared(pv311, monkeypatch):
    """Only candidates with a twin in duration get a path signature (``_twins``); the lists are those made
    when every word's signature is compared, on goals where one path is found many times (straight lines
    out of a hole, a turn on the root grid) and on ordinary ones."""
    import dp3_cp.motion.planner as planner
    goals = [((-16.0, 0.0, 0.0), True), ((-30.0, 0.0, 0.0), True), ((16.0, 0.0, 0.0), False),
             ((-8.0, 14.0, math.pi), True), ((-12.0, 12.0, math.pi / 2), True), ((5.0, -20.0, -2.0), True)]
    fast = {(g, leave, tier): LocalPlanner(pv311).candidates(g, leave, tier) for g, leave in goals for tier in (1, 2)}
    monkeypatch.setattr(planner, "_twins", lambda dur, nogc, group=None, tol=1e-7: np.ones(len(dur), bool))
    dropped = 0
    for (g, leave, tier), got in fast.items():
        lst = LocalPlanner(pv311)._tier_list(g, leave, tier)
        ref = lst.all()
        assert [(c.segments, c.duration_s, c.family) for c in got] == [(c.segments, c.duration_s, c.family)
                                                                        for c in ref]
        dropped += lst.pos - len(lst.built)
    assert dropped > 0  # some duplicates were met (and dropped alike)


def test_candidates_are_measured_exactly_without_their_words(pv311):
    """A list sums each candidate's duration, length and cusps without making its word (``path.tally``):
    bit for bit what ``path.measure`` gives on the word; and a candidate is made only when read."""
    for goal, leave in [((-16.0, 0.0, 0.0), True), ((-8.0, 14.0, math.pi), True), ((24.0, 4.0, 0.3), False),
                        ((5.0, -20.0, -2.0), True), ((-3.0, 9.0, math.pi / 2), True)]:
        for tier in (1, 2):
            lst = LocalPlanner(pv311)._tier_list(goal, leave, tier)
            assert lst.index(0) is not None and not lst._made  # rows ordered, nothing made
            for c in lst.all():
                assert (c.duration_s, c.length_m, c.cusps) == pth.measure(c.segments, pv311)
                assert c.duration_s == pth.duration(c.segments, pv311)
