"""One duration growing by d moves every earliest time by at most d (longest paths: a consistent
network's longest path uses the grown constraint at most once) — on random networks with lower and
upper bounds, through the incremental STN, checked against the Floyd-Warshall reference."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings, strategies as st

from dp3_cp.stn import ORIGIN, STN, InconsistentError
from dp3_cp.stn.reference import TOL, floyd_warshall, reference_times, weight_matrix


@st.composite
def networks(draw):
    """A random network on 3-9 points: a precedence DAG (lb >= 0, some finite ub) plus a few
    backward upper bounds; only consistent ones are kept (the rest are refused by the STN)."""
    n = draw(st.integers(3, 9))
    stn = STN()
    pts = [stn.add_point() for _ in range(n)]
    cons = []
    for _ in range(draw(st.integers(n, 3 * n))):
        a, b = sorted(draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=2, unique=True)))
        lb = draw(st.floats(0.0, 100.0))
        ub = draw(st.one_of(st.just(math.inf), st.floats(lb, lb + 200.0)))
        try:
            cons.append(stn.add_constraint(pts[a], pts[b], lb, ub))
        except InconsistentError:
            pass
    return stn, cons


def _grown(stn: STN, c: int, d: float) -> str:
    """Grow constraint ``c``'s lower bound by ``d`` (s) and check the earliest times against the
    reference; which case it was: "refused" (the STN found the network inconsistent), "borderline" (a
    cycle within rounding of the tolerance, which either answer may take) or "checked"."""
    k = stn.constraint(c)
    before = stn.earliest_times().copy()
    try:
        stn.tighten(c, lb=k.lb + d)
    except InconsistentError:
        return "refused"  # the grown duration breaks a deadline: no schedule at all
    after = stn.earliest_times()
    edges = [(x.a, x.b, x.lb, x.ub) for _, x in stn.constraints()]
    ok, ref, _ = reference_times(stn.n_points, edges)
    if not ok:
        assert np.diag(floyd_warshall(weight_matrix(stn.n_points, edges))).min() >= -2 * TOL
        return "borderline"
    np.testing.assert_allclose(after, ref, atol=1e-6)
    moved = after - before
    assert moved.min() >= -1e-6 and moved.max() <= d + 1e-6, (moved, d)
    # the later end point of the grown constraint is at least its start plus the new lower bound
    assert after[k.b] >= after[k.a] + k.lb + d - 1e-6
    assert ORIGIN == 0 and after[ORIGIN] == 0.0
    return "checked"


@given(networks(), st.data())
@settings(max_examples=150, deadline=None)
def test_a_longer_duration_moves_no_earliest_time_by_more_than_its_growth(net, data):
    stn, cons = net
    if not cons:
        return
    c = data.draw(st.sampled_from(cons))
    k = stn.constraint(c)
    # a duration growing within its upper bound (raising the bound too would loosen the network)
    d = data.draw(st.floats(0.5, min(500.0, k.ub - k.lb) if k.ub - k.lb >= 0.5 else 0.5))
    assume(k.lb + d <= k.ub)
    _grown(stn, c, d)


def test_a_cycle_at_the_tolerance_is_taken_either_way():
    """The case hypothesis found (CI, 2026-12-25): lb 1e-9 grown by 128 s against ub 128 s between the
    same two points. The reference's cycle sums to -1.00000008e-9, just past the 1e-9 tolerance, while
    the STN's comparison keeps it within: a network at the tolerance, either answer right."""
    stn = STN()
    a, b, _ = (stn.add_point() for _ in range(3))
    stn.add_constraint(a, b, 0.0, math.inf)
    c = stn.add_constraint(a, b, 1e-9, math.inf)
    stn.add_constraint(a, b, 0.0, 128.0)
    assert _grown(stn, c, 128.0) == "borderline"
