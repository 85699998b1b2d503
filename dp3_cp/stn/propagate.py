"""The propagation of one change of an :class:`~dp3_cp.stn.STN` and its undo (a mixin of the network).

Adding an edge moves earliest times backwards and latest times forwards over the points whose value
actually moves (worklist Bellman-Ford); removing a tight edge resets the region it supported and
re-propagates inside it; every value changed is logged (:class:`Log`) so that a refused change is
rolled back; a negative cycle is traced with parent pointers and named. The network module's
docstring gives the model and the costs; this module holds the graph algorithms only.

Units: seconds.
"""
from __future__ import annotations

import math
from collections import deque

from .errors import InconsistentError

INF = math.inf
TOL = 1e-9  #: tolerance on times (s)
ORIGIN = 0  #: id of the origin time point (the plan's time zero)


class Propagation:
    """The STN's change propagation and undo (``self._est``, ``_lst``, ``_succ``, ``_pred``, ``_edges``,
    ``_cons`` are the network's)."""

    def _insert(self, u: int, v: int, w: float, cid: int, log: "Log") -> int:
        """Add edge u -> v (weight w) and propagate; raises Cycle on a negative cycle."""
        eid = self._link(u, v, w, cid)
        log.edges.append(("link", eid))
        mark = len(log.est)
        try:
            self._raise_earliest(u, v, w, log.est)
        except NeedTrace:  # rare: redo the propagation with parent pointers to name the cycle
            self._undo_values(log, mark, len(log.lst))
            self._trace_cycle(u, v, w, eid, log.est)
        self._lower_latest(u, v, w, log.lst)
        return eid

    def _delete(self, eid: int, log: "Log") -> None:
        """Remove edge ``eid`` and recompute the points it supported."""
        u, v, w, cid = self._unlink(eid)
        log.edges.append(("unlink", eid, u, v, w, cid))
        self._reset_earliest(u, v, w, log.est)
        self._reset_latest(u, v, w, log.lst)

    def _undo_values(self, log: "Log", est_mark: int, lst_mark: int) -> None:
        """Restore the values logged after the marks (positions in the logs), latest change first."""
        est, lst = self._est, self._lst
        e = log.est
        for i in range(len(e) - 2, est_mark - 1, -2):
            est[e[i]] = e[i + 1]
        del e[est_mark:]
        m = log.lst
        for i in range(len(m) - 2, lst_mark - 1, -2):
            lst[m[i]] = m[i + 1]
        del m[lst_mark:]

    def _rollback(self, log: "Log") -> None:
        self._undo_values(log, 0, 0)
        for entry in reversed(log.edges):
            if entry[0] == "link":
                self._unlink(entry[1])
            elif entry[0] == "bounds":
                _, c, lb, ub, e_ub, e_lb = entry
                rec = self._cons[c]
                rec[2], rec[3], rec[5], rec[6] = lb, ub, e_ub, e_lb
            else:  # unlink: put the edge back under its old id
                _, eid, u, v, w, cid = entry
                self._succ[u][eid] = (v, w)
                self._pred[v][eid] = (u, w)
                self._edges[eid] = (u, v, w, cid)

    def _raise_earliest(self, u: int, v: int, w: float, log: list) -> None:
        """Earliest times after adding u -> v: est[u] >= est[v] - w, and so on backwards.

        Logs (point, old value) pairs flat in ``log``; raises NeedTrace if ``v`` would
        move (a negative cycle through the new edge).
        """
        est = self._est
        new = est[v] - w
        if not new > est[u] + TOL:
            return
        log.append(u)
        log.append(est[u])
        est[u] = new
        self._drain_earliest(deque([u]), v, log)

    def _drain_earliest(self, queue: deque, stop: int, log: list) -> None:
        """Worklist Bellman-Ford backwards from the raised points in ``queue``: est[x] >= est[y] - w
        for every edge x -> y; logs (point, old value) pairs flat in ``log``; raises NeedTrace when
        ``stop`` would have to move (a negative cycle)."""
        est, pred = self._est, self._pred
        pop, push, push_log, tol = queue.popleft, queue.append, log.append, TOL
        while queue:
            y = pop()
            ey = est[y]
            for x, w2 in pred[y].values():
                cand = ey - w2
                if cand > est[x] + tol:
                    if x == stop:
                        raise NeedTrace
                    push_log(x)
                    push_log(est[x])
                    est[x] = cand
                    push(x)

    def _drain_latest(self, queue: deque, log: list) -> None:
        """Worklist Bellman-Ford forwards from the lowered points in ``queue``: lst[y] <= lst[x] + w
        for every edge x -> y; logs (point, old value) pairs flat in ``log``. Terminates because the
        earliest-time pass has already refused any negative cycle."""
        lst, succ = self._lst, self._succ
        pop, push, push_log, tol = queue.popleft, queue.append, log.append, TOL
        while queue:
            x = pop()
            lx = lst[x]
            for y, w2 in succ[x].values():
                cand = lx + w2
                if cand < lst[y] - tol:
                    push_log(y)
                    push_log(lst[y])
                    lst[y] = cand
                    push(y)

    def _trace_cycle(self, u: int, v: int, w: float, eid: int, log: list) -> None:
        """The propagation of :meth:`_raise_earliest` with parent pointers; raises the Cycle found."""
        est = self._est
        parent: dict[int, tuple[int, int]] = {u: (eid, v)}  # node -> (edge, node it was raised from)
        log.append(u)
        log.append(est[u])
        est[u] = est[v] - w
        queue = deque([u])
        while queue:
            y = queue.popleft()
            ey = est[y]
            for e2, (x, w2) in self._pred[y].items():
                cand = ey - w2
                if cand > est[x] + TOL:
                    if x == v:
                        raise self._cycle(parent, v, y, e2)
                    log.append(x)
                    log.append(est[x])
                    est[x] = cand
                    parent[x] = (e2, y)
                    queue.append(x)
        raise AssertionError("negative cycle not found again")  # pragma: no cover

    def _lower_latest(self, u: int, v: int, w: float, log: list) -> None:
        """Latest times after adding u -> v: lst[v] <= lst[u] + w, and so on forwards.

        Terminates: the earliest-time pass has already refused any negative cycle.
        """
        lst = self._lst
        new = lst[u] + w
        if not new < lst[v] - TOL:
            return
        log.append(v)
        log.append(lst[v])
        lst[v] = new
        self._drain_latest(deque([v]), log)

    def _reset_earliest(self, u: int, v: int, w: float, log: list) -> None:
        """Earliest times after removing u -> v (see the module docstring)."""
        est, pred, succ = self._est, self._pred, self._succ
        if u == ORIGIN or est[u] > est[v] - w + TOL:
            return  # the edge did not support est[u]
        region = {u}
        stack = [u]
        while stack:  # points supported through tight edges by u
            y = stack.pop()
            ey = est[y]
            for x, w2 in pred[y].values():
                if x != ORIGIN and x not in region and est[x] <= ey - w2 + TOL:
                    region.add(x)
                    stack.append(x)
        for x in region:  # reset from the neighbours outside the region
            best = -INF
            for y, w2 in succ[x].values():
                if y not in region:
                    cand = est[y] - w2
                    if cand > best:
                        best = cand
            log.append(x)
            log.append(est[x])
            est[x] = best
        queue = deque(x for x in region if est[x] > -INF)
        queued = set(queue)
        while queue:
            y = queue.popleft()
            queued.discard(y)
            ey = est[y]
            for x, w2 in pred[y].values():
                cand = ey - w2
                if cand > est[x] + TOL:
                    log.append(x)
                    log.append(est[x])
                    est[x] = cand
                    if x not in queued:
                        queued.add(x)
                        queue.append(x)

    def _reset_latest(self, u: int, v: int, w: float, log: list) -> None:
        """Latest times after removing u -> v (see the module docstring)."""
        lst, pred, succ = self._lst, self._pred, self._succ
        if v == ORIGIN or lst[v] == INF or lst[v] < lst[u] + w - TOL:
            return  # the edge did not support lst[v]
        region = {v}
        stack = [v]
        while stack:
            x = stack.pop()
            lx = lst[x]
            for y, w2 in succ[x].values():
                if y != ORIGIN and y not in region and lst[y] != INF and lst[y] >= lx + w2 - TOL:
                    region.add(y)
                    stack.append(y)
        for y in region:
            best = INF
            for x, w2 in pred[y].values():
                if x not in region:
                    cand = lst[x] + w2
                    if cand < best:
                        best = cand
            log.append(y)
            log.append(lst[y])
            lst[y] = best
        queue = deque(y for y in region if lst[y] < INF)
        queued = set(queue)
        while queue:
            x = queue.popleft()
            queued.discard(x)
            lx = lst[x]
            for y, w2 in succ[x].values():
                cand = lx + w2
                if cand < lst[y] - TOL:
                    log.append(y)
                    log.append(lst[y])
                    lst[y] = cand
                    if y not in queued:
                        queued.add(y)
                        queue.append(y)

    def _cycle(self, parent: dict[int, tuple[int, int]], v: int, y: int, e2: int) -> "Cycle":
        """The negative cycle v -(e2)-> y -> ... -> u -(new edge)-> v, from parent pointers."""
        eids = [e2]
        index = {v: 0, y: 1}
        node = y
        while node != v:
            e, node = parent[node]
            eids.append(e)
            if node != v and node in index:  # a loop among the parent pointers: itself a negative cycle
                eids = eids[index[node]:]
                break
            index[node] = len(index)
        return Cycle(eids)

    def _error(self, cyc: "Cycle", refused: int | None) -> InconsistentError:
        labels, ids = [], []
        weight = 0.0
        for e in cyc.eids:
            x, y, w, cid = self._edges[e]
            weight += w
            if ids and ids[-1] == (None if cid == refused else cid):
                continue  # both edges of one constraint: name it once
            labels.append(self._cons[cid][4])
            ids.append(None if cid == refused else cid)
        return InconsistentError(labels, ids, weight)


class Log:
    """Undo log of one change: (point, old value) pairs, flat, per value list; edge operations."""

    __slots__ = ("est", "lst", "edges")

    def __init__(self) -> None:
        self.est: list = []
        self.lst: list = []
        self.edges: list = []

    def changes(self) -> int:
        return (len(self.est) + len(self.lst)) // 2


class NeedTrace(Exception):
    """Internal: a propagation met a negative cycle; run it again with parent pointers."""


class Cycle(Exception):
    """Internal: the edge ids of a negative cycle found during propagation."""

    def __init__(self, eids: list[int]):
        self.eids = eids
