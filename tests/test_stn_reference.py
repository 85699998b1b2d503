"""The Floyd-Warshall reference against networkx's Bellman-Ford, and the APSP baseline."""
from __future__ import annotations

import math

import networkx as nx
import numpy as np
from hypothesis import given, settings, strategies as st

from dp3_cp.stn import STN
from dp3_cp.stn.reference import APSPNetwork, dag_all_pairs, floyd_warshall, reference_times, weight_matrix

INF = math.inf


@st.composite
def constraint_sets(draw):
    n = draw(st.integers(2, 8))
    cons = []
    for _ in range(draw(st.integers(1, 14))):
        a, b = draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=2, unique=True))
        lb = draw(st.one_of(st.just(-INF), st.integers(-10, 20)))
        ub = draw(st.one_of(st.just(INF), st.integers(-10, 30)))
        cons.append((a, b, float(lb), float(ub)))
    return n, cons


def nx_graph(n, cons):
    g = nx.DiGraph()
    g.add_nodes_from(range(n))
    w = weight_matrix(n, cons)
    for i in range(n):
        for j in range(n):
            if i != j and w[i, j] < INF:
                g.add_edge(i, j, weight=float(w[i, j]))
    return g


@settings(max_examples=120, deadline=None)
@given(constraint_sets())
def test_floyd_warshall_matches_bellman_ford(data):
    n, cons = data
    g = nx_graph(n, cons)
    consistent, est, lst = reference_times(n, cons)
    assert consistent == (not nx.negative_edge_cycle(g))
    if consistent:
        d = floyd_warshall(weight_matrix(n, cons))
        for s in range(n):
            dist = nx.single_source_bellman_ford_path_length(g, s)
            for t in range(n):
                assert d[s, t] == dist.get(t, INF)
        assert lst[0] == 0.0 and est[0] == 0.0


def test_lb_above_ub_is_a_negative_cycle():
    consistent, _, _ = reference_times(2, [(0, 1, 5.0, 3.0)])
    assert not consistent


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 6), st.integers(0, 40)), min_size=1, max_size=12))
def test_apsp_windows_match_floyd_warshall(posts):
    """Posting windows incrementally in O(n^2) equals a Floyd-Warshall from scratch."""
    stn = STN()
    pts = [stn.add_point(f"p{i}") for i in range(1, 7)]
    for a, b, d in zip(pts, pts[1:], (3, 1, 4, 1, 5)):
        stn.add_constraint(a, b, d)
    apsp = APSPNetwork(stn)
    for p, t in posts:
        lb = max(t, stn.earliest(p))
        stn.not_before(p, lb)
        apsp.set_window(p, lb, INF)
        ok, est, lst = reference_times(stn.n_points, [(c.a, c.b, c.lb, c.ub) for _, c in stn.constraints()])
        assert ok
        np.testing.assert_array_equal(apsp.earliest_times(), est)
        np.testing.assert_array_equal(apsp.latest_times(), lst)


@settings(max_examples=60, deadline=None)
@given(constraint_sets())
def test_dag_all_pairs_equals_floyd_warshall(data):
    n, cons = data
    dag = dag_all_pairs(n, cons)
    g = nx_graph(n, cons)
    if not nx.is_directed_acyclic_graph(g):
        assert dag is None
    else:
        np.testing.assert_array_equal(dag, floyd_warshall(weight_matrix(n, cons)))


def test_dag_all_pairs_on_a_chain():
    """Only lower bounds: a DAG; the matrix is the Floyd-Warshall one."""
    cons = [(0, 1, 0.0, INF), (0, 2, 0.0, INF), (1, 2, 5.0, INF), (0, 3, 0.0, INF), (2, 3, 2.0, INF)]
    dag = dag_all_pairs(4, cons)
    assert dag is not None
    np.testing.assert_array_equal(dag, floyd_warshall(weight_matrix(4, cons)))
    assert dag[3, 0] == -7.0
