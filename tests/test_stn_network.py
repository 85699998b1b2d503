"""The incremental STN against the Floyd-Warshall reference after every operation."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import event, given, settings, strategies as st

from dp3_cp.stn import ORIGIN, STN, InconsistentError
from dp3_cp.stn.reference import reference_times

INF = math.inf


def constraint_tuples(stn: STN) -> dict[int, tuple[int, int, float, float]]:
    return {c: (k.a, k.b, k.lb, k.ub) for c, k in stn.constraints()}


def reference(n: int, cons) -> tuple[bool, np.ndarray, np.ndarray]:
    return reference_times(n, list(cons))


def assert_matches_reference(stn: STN) -> None:
    ok, est, lst = reference(stn.n_points, constraint_tuples(stn).values())
    assert ok
    np.testing.assert_allclose(stn.earliest_times(), est, rtol=0, atol=1e-6)
    got = stn.latest_times()
    assert np.array_equal(np.isinf(got), np.isinf(lst))
    fin = np.isfinite(lst)
    np.testing.assert_allclose(got[fin], lst[fin], rtol=0, atol=1e-6)


def snapshot(stn: STN):
    return stn.earliest_times(), stn.latest_times(), constraint_tuples(stn)


def assert_unchanged(stn: STN, before) -> None:
    est, lst, cons = before
    np.testing.assert_array_equal(stn.earliest_times(), est)
    np.testing.assert_array_equal(stn.latest_times(), lst)
    assert constraint_tuples(stn) == cons


def assert_names_negative_cycle(stn: STN, err: InconsistentError, refused: tuple[int, int, float, float],
                                replaced: int | None) -> None:
    """The constraints the error names form, on their own, an inconsistent network.

    ``refused`` is the new constraint (id ``None``) or the new bounds of ``replaced``.
    """
    assert err.weight < 0
    assert len(err.cycle) == len(err.constraint_ids) >= 1
    assert replaced in err.constraint_ids
    cons = constraint_tuples(stn)
    sub = [refused if c == replaced else cons[c] for c in err.constraint_ids]
    ok, _, _ = reference(stn.n_points, sub)
    assert not ok
    labels = {c: k.label for c, k in stn.constraints()}
    for c, lab in zip(err.constraint_ids, err.cycle):
        if c is not None:
            assert labels[c] == lab


# ------------------------------------------------------------------ random operation sequences

bound = st.integers(-15, 40).map(float)


@st.composite
def scenarios(draw):
    """A chain of points (the DAG-ish backbone of a plan) plus random operations."""
    n = draw(st.integers(2, 9))
    windows = [(float(draw(st.integers(0, 10))), draw(st.one_of(st.just(INF), st.integers(20, 90).map(float))))
               for _ in range(n)]
    chain = [(float(draw(st.integers(0, 8))), draw(st.one_of(st.just(INF), st.integers(8, 25).map(float))))
             for _ in range(n - 1)]
    ops = []
    for _ in range(draw(st.integers(1, 16))):
        kind = draw(st.sampled_from(["add", "add", "add", "tighten", "remove", "happened", "not_before"]))
        if kind == "add":
            a, b = draw(st.lists(st.integers(0, n), min_size=2, max_size=2, unique=True))
            lb = draw(st.one_of(st.just(-INF), bound))
            ub = draw(st.one_of(st.just(INF), bound))
            ops.append(("add", a, b, lb, ub))
        elif kind == "tighten":
            ops.append(("tighten", draw(st.integers(0, 1000)), draw(st.one_of(st.none(), bound)),
                        draw(st.one_of(st.none(), st.just(INF), bound))))
        elif kind == "remove":
            ops.append(("remove", draw(st.integers(0, 1000))))
        else:
            ops.append((kind, draw(st.integers(1, n)), float(draw(st.integers(0, 80)))))
    return windows, chain, ops


def try_op(stn: STN, new: tuple[int, int, float, float], replaced: int | None, apply) -> bool:
    """Apply a change; check it against the reference. Returns True if it was accepted."""
    cons = constraint_tuples(stn)
    if replaced is not None:
        cons[replaced] = new
        proposal = cons.values()
    else:
        proposal = list(cons.values()) + [new]
    ok, _, _ = reference(stn.n_points, proposal)
    before = snapshot(stn)
    event("accepted" if ok else "refused")
    if ok:
        apply()
        assert_matches_reference(stn)
        return True
    with pytest.raises(InconsistentError) as info:
        apply()
    assert_unchanged(stn, before)
    assert_names_negative_cycle(stn, info.value, new, replaced)
    return False


@settings(max_examples=150, deadline=None)
@given(scenarios())
def test_incremental_matches_floyd_warshall(scenario):
    windows, chain, ops = scenario
    stn = STN()
    pts = [stn.add_point(f"p{i}", lb, ub) for i, (lb, ub) in enumerate(windows, start=1)]
    assert_matches_reference(stn)
    added: list[int] = []
    for (a, b), (lb, ub) in zip(zip(pts, pts[1:]), chain):
        box = {}
        if try_op(stn, (a, b, lb, ub), None, lambda: box.setdefault("c", stn.add_constraint(a, b, lb, ub))):
            added.append(box["c"])
    for op in ops:
        kind = op[0]
        if kind == "add":
            _, a, b, lb, ub = op
            if lb > ub:
                with pytest.raises(InconsistentError):
                    stn.add_constraint(a, b, lb, ub)
                continue
            box = {}
            if try_op(stn, (a, b, lb, ub), None, lambda: box.setdefault("c", stn.add_constraint(a, b, lb, ub))):
                added.append(box["c"])
        elif kind == "tighten":
            all_ids = sorted(constraint_tuples(stn))
            c = all_ids[op[1] % len(all_ids)]
            k = stn.constraint(c)
            lb = k.lb if op[2] is None else op[2]
            ub = k.ub if op[3] is None else op[3]
            if k.a == ORIGIN and stn.window(k.b) == c and not math.isfinite(lb):
                continue
            if lb > ub:
                with pytest.raises(InconsistentError):
                    stn.tighten(c, lb, ub)
                continue
            try_op(stn, (k.a, k.b, lb, ub), c, lambda: stn.tighten(c, lb, ub))
        elif kind == "remove":
            if not added:
                continue
            c = added.pop(op[1] % len(added))
            event("removed")
            stn.remove_constraint(c)
            assert c not in constraint_tuples(stn)
            assert_matches_reference(stn)
        elif kind == "happened":
            _, p, t = op
            w = stn.window(p)
            try_op(stn, (ORIGIN, p, t, t), w, lambda: stn.happened(p, t))
        else:
            _, p, t = op
            w = stn.window(p)
            k = stn.constraint(w)
            try_op(stn, (ORIGIN, p, max(k.lb, t), k.ub), w, lambda: stn.not_before(p, t))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 6), st.integers(1, 6), st.integers(-10, 10).map(float)),
                min_size=1, max_size=20))
def test_random_dense_networks(edges):
    """Dense random difference constraints without a backbone: inconsistency found exactly."""
    stn = STN()
    for i in range(1, 7):
        stn.add_point(f"p{i}", 0.0, 50.0)
    for a, b, w in edges:
        if a == b:
            continue
        try_op(stn, (a, b, -INF, w), None, lambda: stn.add_constraint(a, b, ub=w))


# ------------------------------------------------------------------ specific behaviour

def test_cycle_names_the_constraints_in_order():
    stn = STN()
    a, b, c = (stn.add_point(n) for n in "abc")
    ab = stn.add_constraint(a, b, 10, label="a before b")
    bc = stn.add_constraint(b, c, 10, label="b before c")
    with pytest.raises(InconsistentError) as info:
        stn.add_constraint(c, a, 0, label="c before a")
    err = info.value
    assert set(err.cycle) == {"a before b", "b before c", "c before a"}
    assert set(err.constraint_ids) == {ab, bc, None}
    assert err.weight == -20
    assert "c before a" in str(err)
    assert stn.n_constraints == 5  # three windows and two constraints


def test_executive_posts():
    stn = STN()
    s, e = stn.add_point("drill.start"), stn.add_point("drill.end")
    nxt = stn.add_point("next.start")
    stn.add_constraint(s, e, 600)
    stn.add_constraint(e, nxt, 0)
    stn.happened(s, 100.0)
    assert stn.is_fixed(s) and not stn.is_fixed(e)
    assert (stn.earliest(e), stn.latest(e)) == (700.0, INF)
    stn.not_before(e, 750.0)  # still drilling at 750 s
    assert stn.earliest(nxt) == 750.0
    stn.not_before(e, 720.0)  # an older observation changes nothing
    assert stn.earliest(e) == 750.0
    stn.happened(e, 800.0)
    assert stn.earliest(nxt) == 800.0 and stn.latest(s) == 100.0
    with pytest.raises(InconsistentError):
        stn.happened(nxt, 790.0)  # before its predecessor ended
    assert stn.earliest(nxt) == 800.0


def test_deadline_missed_is_inconsistent():
    stn = STN()
    p = stn.add_point("p", 0.0, 100.0)
    with pytest.raises(InconsistentError) as info:
        stn.not_before(p, 120.0)
    assert info.value.constraint_ids == (stn.window(p),)
    assert stn.earliest(p) == 0.0 and stn.latest(p) == 100.0


def test_removal_recomputes_only_supported_points():
    stn = STN()
    a, b, c, d = (stn.add_point(n) for n in "abcd")
    stn.add_constraint(a, b, 5)
    k = stn.add_constraint(b, c, 50)
    stn.add_constraint(a, d, 3)
    stn.add_constraint(c, d, 1)
    assert stn.earliest(d) == 56
    stn.remove_constraint(k)
    np.testing.assert_array_equal(stn.earliest_times(), [0, 0, 5, 0, 3])
    assert_matches_reference(stn)


def test_copy_is_independent():
    stn = STN()
    a, b = stn.add_point("a"), stn.add_point("b")
    stn.add_constraint(a, b, 5)
    dup = stn.copy()
    dup.happened(a, 10)
    assert stn.earliest(b) == 5 and dup.earliest(b) == 15
    assert stn.point("b") == dup.point("b") == b


def test_bad_arguments():
    stn = STN()
    a = stn.add_point("a")
    with pytest.raises(ValueError, match="two different points"):
        stn.add_constraint(a, a, 0, 1)
    with pytest.raises(ValueError, match="no time point"):
        stn.add_constraint(a, 7, 0, 1)
    with pytest.raises(ValueError, match="NaN"):
        stn.add_constraint(ORIGIN, a, float("nan"), 1)
    with pytest.raises(ValueError, match="duplicate"):
        stn.add_point("a")
    with pytest.raises(ValueError, match="finite lower bound"):
        stn.add_point("b", lb=-INF)
    with pytest.raises(ValueError, match="cannot be removed"):
        stn.remove_constraint(stn.window(a))
    with pytest.raises(KeyError):
        stn.remove_constraint(99)
    with pytest.raises(InconsistentError):
        stn.add_point("c", 5.0, 1.0)
    assert stn.n_points == 2


@st.composite
def batches(draw):
    n = draw(st.integers(2, 7))
    chain = [float(draw(st.integers(0, 12))) for _ in range(n - 1)]
    extra = [(*draw(st.lists(st.integers(1, n), min_size=2, max_size=2, unique=True)),
              float(draw(st.integers(-5, 10)))) for _ in range(draw(st.integers(0, 4)))]
    rounds = []
    for _ in range(draw(st.integers(1, 5))):
        pts = draw(st.lists(st.integers(1, n), min_size=1, max_size=n, unique=True))
        posts = []
        for p in pts:
            lb = float(draw(st.integers(0, 60)))
            ub = draw(st.one_of(st.just(INF), st.integers(0, 40).map(lambda d, lb=lb: lb + d)))
            posts.append((p, lb, float(ub)))
        rounds.append(posts)
    return n, chain, extra, rounds


@settings(max_examples=120, deadline=None)
@given(batches())
def test_post_windows_matches_reference(data):
    """Several windows posted at once (tightened and loosened): equal to the reference, atomic."""
    n, chain, extra, rounds = data
    stn = STN()
    pts = [stn.add_point(f"p{i}") for i in range(1, n + 1)]
    for (a, b), d in zip(zip(pts, pts[1:]), chain):
        stn.add_constraint(a, b, d)
    for a, b, lb in extra:
        try:
            stn.add_constraint(a, b, lb, label=f"extra {a} {b}")
        except InconsistentError:
            pass
    for posts in rounds:
        cons = constraint_tuples(stn)
        for p, lb, ub in posts:
            cons[stn.window(p)] = (ORIGIN, p, lb, ub)
        ok, _, _ = reference(stn.n_points, cons.values())
        before = snapshot(stn)
        event("accepted" if ok else "refused")
        if ok:
            stn.post_windows(posts)
            assert_matches_reference(stn)
            assert all((stn.constraint(stn.window(p)).lb, stn.constraint(stn.window(p)).ub) == (lb, ub)
                       for p, lb, ub in posts)
        else:
            with pytest.raises(InconsistentError) as info:
                stn.post_windows(posts)
            assert_unchanged(stn, before)
            err = info.value
            assert err.weight < 0 and None not in err.constraint_ids
            ok_sub, _, _ = reference(stn.n_points, [cons[c] for c in err.constraint_ids])
            assert not ok_sub


def test_post_windows_rejects_a_point_twice():
    stn = STN()
    p = stn.add_point("p")
    with pytest.raises(ValueError, match="twice"):
        stn.post_windows([(p, 1.0, 1.0), (p, 2.0, 2.0)])
    assert stn.earliest(p) == 0.0


def test_updates_touch_only_the_affected_points():
    stn = STN()
    A = [stn.add_point(f"a{i}") for i in range(10)]
    B = [stn.add_point(f"b{i}") for i in range(10)]
    chain_a = [stn.add_constraint(x, y, 5) for x, y in zip(A, A[1:])]
    for x, y in zip(B, B[1:]):
        stn.add_constraint(x, y, 5)
    b_before = stn.earliest_times()[B], stn.latest_times()[B]
    stn.not_before(A[0], 100.0)  # shifts chain A only
    assert stn.last_changes == 10
    np.testing.assert_array_equal(stn.earliest_times()[A], 100.0 + 5.0 * np.arange(10))
    stn.not_before(A[0], 50.0)  # older news: nothing
    assert stn.last_changes == 0
    stn.happened(B[3], 15.0)  # at its earliest time: only latest times of b0..b3 move
    assert stn.last_changes == 4
    np.testing.assert_array_equal(stn.latest_times()[B[:4]], [0.0, 5.0, 10.0, 15.0])
    b_before = stn.earliest_times()[B], stn.latest_times()[B]
    implied = stn.add_constraint(A[0], A[9], 10)  # implied by the chain: no value moves
    assert stn.last_changes == 0
    stn.remove_constraint(implied)
    assert stn.last_changes == 0
    stn.remove_constraint(chain_a[4])  # a5..a9 lose their support: only they are recomputed
    assert 5 <= stn.last_changes <= 10
    np.testing.assert_array_equal(stn.earliest_times()[A[5:]], 5.0 * np.arange(5))
    np.testing.assert_array_equal(stn.earliest_times()[B], b_before[0])
    np.testing.assert_array_equal(stn.latest_times()[B], b_before[1])
    assert_matches_reference(stn)
