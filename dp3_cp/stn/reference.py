"""Reference STN solvers on the all-pairs distance matrix: the oracle of the tests
and the baseline of ``dp3 bench stn``.

This is the approach of the paper's framework: keep the full all-pairs
shortest-path matrix ``D`` of the distance graph (``D[i, j]`` bounds
``t_j - t_i`` from above), computed by Floyd-Warshall; earliest times are
``-D[:, 0]``, latest times ``D[0, :]``, and the network is inconsistent iff some
``D[i, i] < 0``. Floyd-Warshall is vectorised with numpy over the two inner loops
(O(n^3) time, O(n^2) memory); :class:`APSPNetwork` adds a constraint in O(n^2)
by relaxing every pair through the new edge, as an all-pairs STP solver does.
For an acyclic distance graph (a plan's network before anything is fixed) the
same matrix comes faster from :func:`dag_all_pairs`, so that the baseline can be
set up on networks of thousands of points.
"""
from __future__ import annotations

import math
from typing import Iterable

import networkx as nx
import numpy as np

from .network import ORIGIN, STN, TOL

INF = math.inf


def weight_matrix(n: int, constraints: Iterable[tuple[int, int, float, float]]) -> np.ndarray:
    """(n, n) edge weights of the distance graph of ``lb <= t_b - t_a <= ub`` constraints (s)."""
    w = np.full((n, n), INF)
    np.fill_diagonal(w, 0.0)
    for a, b, lb, ub in constraints:
        if ub < w[a, b]:
            w[a, b] = ub
        if -lb < w[b, a]:
            w[b, a] = -lb
    return w


def floyd_warshall_step(d: np.ndarray, k: int) -> None:
    """One Floyd-Warshall iteration in place: every pair may now pass through ``k``."""
    np.minimum(d, d[:, k, None] + d[None, k, :], out=d)


def floyd_warshall(w: np.ndarray) -> np.ndarray:
    """All-pairs shortest distances from an (n, n) weight matrix (a new array)."""
    d = np.array(w, dtype=float, copy=True)
    for k in range(d.shape[0]):
        floyd_warshall_step(d, k)
    return d


def dag_all_pairs(n: int, constraints: Iterable[tuple[int, int, float, float]]) -> np.ndarray | None:
    """All-pairs distances by dynamic programming over a topological order, or None if cyclic.

    Equals :func:`floyd_warshall` when the distance graph has no cycle (a plan's
    network before any point is fixed: only lower bounds), in O(n * edges).
    """
    g = nx.DiGraph()
    g.add_nodes_from(range(n))
    for a, b, lb, ub in constraints:
        for x, y, wt in ((a, b, ub), (b, a, -lb)):
            if wt < INF and (not g.has_edge(x, y) or wt < g[x][y]["weight"]):
                g.add_edge(x, y, weight=float(wt))
    if not nx.is_directed_acyclic_graph(g):
        return None
    d = np.full((n, n), INF)
    for x in reversed(list(nx.topological_sort(g))):  # successors first
        row = d[x]
        row[x] = 0.0
        for y, data in g[x].items():
            np.minimum(row, d[y] + data["weight"], out=row)
    return d


def stn_matrix(stn: STN) -> np.ndarray:
    """The weight matrix of an :class:`~dp3_cp.stn.network.STN`'s constraints."""
    return weight_matrix(stn.n_points, ((c.a, c.b, c.lb, c.ub) for _, c in stn.constraints()))


def reference_times(n: int, constraints: Iterable[tuple[int, int, float, float]]
                    ) -> tuple[bool, np.ndarray, np.ndarray]:
    """(consistent, earliest, latest) of a network with origin 0, by Floyd-Warshall (s)."""
    d = floyd_warshall(weight_matrix(n, constraints))
    consistent = bool(np.all(np.diag(d) >= -TOL))
    return consistent, -d[:, ORIGIN], d[ORIGIN, :].copy()


class APSPNetwork:
    """All-pairs STN baseline: the full distance matrix, O(n^2) per added edge.

    Built from the constraints of an :class:`STN` (Floyd-Warshall once); then
    :meth:`set_window` posts a new window ``[lb, ub]`` of a point, as the
    executive does, by relaxing all pairs through its edges. Only tightening is
    supported (a loosening would need a new Floyd-Warshall).
    """

    def __init__(self, stn: STN):
        cons = [(c.a, c.b, c.lb, c.ub) for _, c in stn.constraints()]
        d = dag_all_pairs(stn.n_points, cons)  # same matrix, much faster when acyclic
        self.d = floyd_warshall(weight_matrix(stn.n_points, cons)) if d is None else d
        if np.any(np.diag(self.d) < -TOL):
            raise ValueError("the network is inconsistent")

    def _add_edge(self, u: int, v: int, w: float) -> None:
        d = self.d
        if d[v, u] + w < -TOL:
            raise ValueError(f"edge {u} -> {v} of weight {w} closes a negative cycle")
        if w < d[u, v]:
            np.minimum(d, d[:, u, None] + (w + d[None, v, :]), out=d)

    def set_window(self, p: int, lb: float, ub: float | None) -> None:
        """Post ``lb <= t_p <= ub`` (s; ``ub`` None or inf: no upper bound)."""
        if ub is not None and ub < INF:
            self._add_edge(ORIGIN, p, ub)
        self._add_edge(p, ORIGIN, -lb)

    def earliest_times(self) -> np.ndarray:
        return -self.d[:, ORIGIN]

    def latest_times(self) -> np.ndarray:
        return self.d[ORIGIN, :].copy()
