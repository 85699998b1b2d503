"""Reference STN solvers on the all-pairs distance matrix: the oracle of the tests
and the baseline of ``dp3 bench stn``.

This is the approach of the paper's framework: keep the full all-pairs
shortest-path matrix ``D`` of the distance graph (``D[i, j]`` bounds
``t_j - t_i`` from above), computed by Floyd-Warshall; earliest times are
``-D[:, 0]``, latest times ``D[0, :]``, and the network is inconsistent iff some
``D[i, i] < 0``. Floyd-Warshall is vectorised with numpy over the two inner loops
(O(n^3) time, O(n^2) memory); :class:`APSPNetwork` adds a constraint in O(n^2)
by relaxing every pair through the new edge, as an all-pairs STP solver does.
"""
from __future__ import annotations

import math
from typing import Iterable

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


def floyd_warshall(w: np.ndarray) -> np.ndarray:
    """All-pairs shortest distances from an (n, n) weight matrix (a new array)."""
    d = np.array(w, dtype=float, copy=True)
    for k in range(d.shape[0]):
        np.minimum(d, d[:, k, None] + d[None, k, :], out=d)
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
        self.d = floyd_warshall(stn_matrix(stn))
        if np.any(np.diag(self.d) < -TOL):
            raise ValueError("the network is inconsistent")

    def _add_edge(self, u: int, v: int, w: float) -> None:
        d = self.d
        if d[v, u] + w < -TOL:
            raise ValueError(f"edge {u} -> {v} of weight {w} closes a negative cycle")
        if w < d[u, v]:
            np.minimum(d, d[:, u, None] + (w + d[None, v, :]), out=d)

    def set_window(self, p: int, lb: float, ub: float) -> None:
        """Post ``lb <= t_p <= ub`` (s)."""
        if ub < INF:
            self._add_edge(ORIGIN, p, ub)
        self._add_edge(p, ORIGIN, -lb)

    def earliest_times(self) -> np.ndarray:
        return -self.d[:, ORIGIN]

    def latest_times(self) -> np.ndarray:
        return self.d[ORIGIN, :].copy()
