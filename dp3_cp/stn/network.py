"""An incremental Simple Temporal Network (STN): time points, distance constraints,
earliest and latest times kept up to date change by change.

Written by hand: no maintained Python STN library exists (networkx has shortest
paths but recomputes them from scratch and cannot undo a refused change), and the
executive needs updates that touch only what a change affects.

Model. Time points are ints; point 0 is the origin, the plan's time zero. A
constraint ``lb <= t_b - t_a <= ub`` (s; ``lb`` may be -inf, ``ub`` +inf) is two
edges of the distance graph, ``a -> b`` of weight ``ub`` and ``b -> a`` of weight
``-lb``. Every point has a *window* constraint from the origin, ``[lb, ub]``
(default ``[0, inf)``: nothing happens before time zero), with a finite ``lb``;
the executive posts observations by changing windows (:meth:`STN.happened`,
:meth:`STN.not_before`). The network keeps

- ``earliest(p) = -d(p, 0)``, the earliest consistent time (finite: the window
  gives every point a path to the origin), and
- ``latest(p) = d(0, p)``, the latest consistent time (may be ``inf``),

where ``d`` is the shortest-path distance of the distance graph. Together they are
the tightest bounds of each point over all solutions; the earliest times are one
solution (the "optimistic" schedule), and so are the latest where finite.

Changes.

- Adding an edge (a new constraint, or a tightened bound) runs a worklist
  Bellman-Ford (FIFO queue) from the edge's endpoint, only over the points whose
  earliest (latest) time actually moves. The earliest times are exact
  shortest distances of a graph without negative cycles in which every node
  reaches the origin, so a new edge ``u -> v`` closes a negative cycle exactly
  when the propagation would move ``v`` itself. Then the propagation is run
  again with parent pointers to read the cycle off, every value changed is
  restored from an undo log, the edges are taken out again, and
  :class:`~dp3_cp.stn.errors.InconsistentError` names the constraints on the cycle.
- Removing an edge (a removed constraint, or a loosened bound): if the edge is
  not tight (it does not support its endpoint's value) nothing changes. Otherwise
  the affected region is the set of points whose value is supported through
  tight edges by that endpoint (found by a search over tight edges only); their
  values are reset from the neighbours outside the region and re-propagated
  inside it. Points outside the region keep their values untouched. Removal never
  fails. A change of bounds (:meth:`STN.tighten`) is a removal of the loosened
  side and an addition of the tightened side, undone as a whole if refused.
- Posting many windows at once (:meth:`STN.post_windows`, the executive's tick)
  links all the tightened window edges and propagates once from all of them;
  as every such edge touches the origin, a negative cycle shows as the origin
  having to move. A refused batch is replayed post by post to name the cycle.

Values are compared with a tolerance ``TOL`` (1e-9 s): a move smaller than that is
no move, and a cycle of weight above ``-TOL`` counts as consistent (so fixing a
point exactly at its computed earliest time is never refused for rounding).

Cost: an update costs the number of points whose value moves times their degree;
there is no all-pairs matrix (memory is linear in the network's size).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Iterable, Iterator

import numpy as np

from .errors import InconsistentError
from .propagate import INF, ORIGIN, TOL, Cycle, Log, NeedTrace, Propagation


@dataclass(frozen=True)
class Constraint:
    """``lb <= t_b - t_a <= ub`` (s), as stored in an :class:`STN`."""

    a: int
    b: int
    lb: float
    ub: float
    label: str


def _check_bound(x: float, what: str) -> float:
    x = float(x)
    if math.isnan(x):
        raise ValueError(f"{what}: expected a number, got NaN")
    return x


class STN(Propagation):
    """A simple temporal network with incremental propagation (see the module docstring).

    Point ids are ints, 0 being the origin; constraint ids are ints. Times in s.
    """

    def __init__(self) -> None:
        self._names: list[str] = ["origin"]
        self._index: dict[str, int] = {"origin": ORIGIN}
        self._est: list[float] = [0.0]
        self._lst: list[float] = [0.0]
        #: succ[x][eid] = (y, w): edge x -> y of weight w (t_y - t_x <= w); pred[y][eid] = (x, w)
        self._succ: list[dict[int, tuple[int, float]]] = [{}]
        self._pred: list[dict[int, tuple[int, float]]] = [{}]
        self._edges: dict[int, tuple[int, int, float, int]] = {}  #: eid -> (x, y, w, cid)
        self._cons: dict[int, list] = {}  #: cid -> [a, b, lb, ub, label, eid_ub, eid_lb]
        self._window: list[int | None] = [None]
        self._next_cid = 0
        self._next_eid = 0
        #: earliest/latest values changed by the last change (a value changed twice counts twice)
        self.last_changes = 0

    # ------------------------------------------------------------------ queries

    @property
    def n_points(self) -> int:
        """Number of time points, the origin included."""
        return len(self._names)

    @property
    def n_constraints(self) -> int:
        """Number of constraints, the points' windows included."""
        return len(self._cons)

    def name(self, p: int) -> str:
        return self._names[p]

    def point(self, name: str) -> int:
        """Id of the point called ``name`` (KeyError if none)."""
        return self._index[name]

    def window(self, p: int) -> int:
        """Id of the window constraint ``origin -> p`` of point ``p``."""
        c = self._window[p]
        if c is None:
            raise ValueError("the origin has no window")
        return c

    def constraint(self, c: int) -> Constraint:
        a, b, lb, ub, label = self._cons[c][:5]
        return Constraint(a, b, lb, ub, label)

    def constraints(self) -> Iterator[tuple[int, Constraint]]:
        """(id, constraint) of every constraint, windows included."""
        for c in self._cons:
            yield c, self.constraint(c)

    def earliest(self, p: int) -> float:
        """Earliest consistent time of ``p`` (s)."""
        return self._est[p]

    def latest(self, p: int) -> float:
        """Latest consistent time of ``p`` (s; ``inf`` if unbounded)."""
        return self._lst[p]

    def earliest_times(self) -> np.ndarray:
        """Earliest times of all points (s), indexed by point id."""
        return np.array(self._est, dtype=float)

    def latest_times(self) -> np.ndarray:
        """Latest times of all points (s; ``inf`` where unbounded), indexed by point id."""
        return np.array(self._lst, dtype=float)

    def is_fixed(self, p: int) -> bool:
        """True if ``p``'s window is a single time (it has happened)."""
        if p == ORIGIN:
            return True
        _, _, lb, ub = self._cons[self.window(p)][:4]
        return lb == ub

    def copy(self) -> "STN":
        """An independent copy."""
        new = STN.__new__(STN)
        new._names = list(self._names)
        new._index = dict(self._index)
        new._est = list(self._est)
        new._lst = list(self._lst)
        new._succ = [dict(d) for d in self._succ]
        new._pred = [dict(d) for d in self._pred]
        new._edges = dict(self._edges)
        new._cons = {c: list(rec) for c, rec in self._cons.items()}
        new._window = list(self._window)
        new._next_cid = self._next_cid
        new._next_eid = self._next_eid
        new.last_changes = self.last_changes
        return new

    # ------------------------------------------------------------------ changes

    def add_point(self, name: str | None = None, lb: float = 0.0, ub: float = INF) -> int:
        """A new time point with window ``lb <= t_p <= ub`` (s, ``lb`` finite); returns its id."""
        lb = _check_bound(lb, "lb")
        ub = _check_bound(ub, "ub")
        p = len(self._names)
        name = f"p{p}" if name is None else str(name)
        if name in self._index:
            raise ValueError(f"duplicate time point name {name!r}")
        if not math.isfinite(lb):
            raise ValueError(f"{name}: a window needs a finite lower bound, got {lb}")
        if ub == -INF:
            raise ValueError(f"{name}: a window's upper bound cannot be -inf")
        label = f"{name} window"
        if lb > ub + TOL:
            raise InconsistentError([label], [None], ub - lb)
        self._names.append(name)
        self._index[name] = p
        self._succ.append({})
        self._pred.append({})
        self._est.append(lb)
        self._lst.append(ub)
        cid = self._new_cid()
        self._cons[cid] = [ORIGIN, p, lb, ub, label, None, None]
        self._window.append(cid)
        rec = self._cons[cid]
        # a fresh point only has its window: the values above are already exact
        rec[5] = self._link(ORIGIN, p, ub, cid) if ub < INF else None
        rec[6] = self._link(p, ORIGIN, -lb, cid)
        self.last_changes = 0
        return p

    def add_constraint(self, a: int, b: int, lb: float = -INF, ub: float = INF, label: str | None = None) -> int:
        """Post ``lb <= t_b - t_a <= ub`` (s); returns its id.

        Raises InconsistentError (network unchanged) if it closes a negative cycle.
        """
        self._check_point(a)
        self._check_point(b)
        if a == b:
            raise ValueError(f"a constraint needs two different points, got {a} twice")
        lb = _check_bound(lb, "lb")
        ub = _check_bound(ub, "ub")
        if lb == INF or ub == -INF:
            raise ValueError(f"bounds [{lb}, {ub}] admit no time difference")
        if label is None:
            label = f"{self._names[a]} -> {self._names[b]}"
        if lb > ub + TOL:
            raise InconsistentError([label], [None], ub - lb)
        cid = self._new_cid()
        self._cons[cid] = rec = [a, b, lb, ub, label, None, None]
        log = Log()
        try:
            if ub < INF:
                rec[5] = self._insert(a, b, ub, cid, log)
            if lb > -INF:
                rec[6] = self._insert(b, a, -lb, cid, log)
        except Cycle as cyc:
            err = self._error(cyc, refused=cid)
            self._rollback(log)
            del self._cons[cid]
            self.last_changes = 0
            raise err from None
        self.last_changes = log.changes()
        return cid

    def remove_constraint(self, c: int) -> None:
        """Remove constraint ``c``; only the points it supported are recomputed."""
        rec = self._cons.get(c)
        if rec is None:
            raise KeyError(f"no constraint {c}")
        if rec[0] == ORIGIN and self._window[rec[1]] == c:
            raise ValueError(f"{rec[4]}: a point's window cannot be removed; loosen it with tighten()")
        log = Log()
        for k in (5, 6):
            if rec[k] is not None:
                self._delete(rec[k], log)
        del self._cons[c]
        self.last_changes = log.changes()

    def tighten(self, c: int, lb: float | None = None, ub: float | None = None) -> None:
        """Change the bounds of constraint ``c`` (``None`` keeps a bound); looser bounds are allowed.

        Raises InconsistentError (network unchanged) if the new bounds close a negative cycle.
        """
        new_lb, new_ub = self._new_bounds(c, lb, ub)
        log = Log()
        try:
            self._tighten(c, new_lb, new_ub, log)
        except Cycle as cyc:
            err = self._error(cyc, refused=None)
            self._rollback(log)
            self.last_changes = 0
            raise err from None
        self.last_changes = log.changes()

    def happened(self, p: int, t: float) -> None:
        """Post that ``p`` happened at time ``t`` (s): its window becomes ``[t, t]``."""
        self.tighten(self.window(p), lb=t, ub=t)

    def not_before(self, p: int, t: float) -> None:
        """Post that ``p`` cannot happen before ``t`` (s), e.g. it has not happened at time ``t``.

        Raises the window's lower bound to ``t`` if it is lower; nothing otherwise.
        """
        c = self.window(p)
        if t > self._cons[c][2]:
            self.tighten(c, lb=t)
        else:
            self.last_changes = 0

    def post_windows(self, posts: Iterable[tuple[int, float | None, float | None]]) -> None:
        """Set the windows ``[lb, ub]`` (s; ``None`` keeps a bound) of several points at once.

        The executive's tick: all observations go in together and are propagated in
        one multi-source pass, so a delay that several posts push downstream is
        propagated once. Atomic: on a negative cycle nothing changes and the
        InconsistentError names one negative cycle among the new bounds (and the
        other constraints). Each point at most once.
        """
        prepared: list[tuple[int, float, float]] = []
        seen: set[int] = set()
        for p, lb, ub in posts:
            c = self.window(p)
            if p in seen:
                raise ValueError(f"{self._names[p]}: posted twice in one batch")
            seen.add(p)
            prepared.append((c, *self._new_bounds(c, lb, ub)))
        log = Log()
        try:
            self._post_windows(prepared, log)
            self.last_changes = log.changes()
            return
        except NeedTrace:
            self._rollback(log)
            self.last_changes = 0
        log = Log()  # again one by one, to name the cycle: all loosenings first, then each tightening
        try:
            for c, lb, ub in prepared:
                self._tighten(c, min(lb, self._cons[c][2]), max(ub, self._cons[c][3]), log)
            for c, lb, ub in prepared:
                self._tighten(c, lb, ub, log)
        except Cycle as cyc:
            err = self._error(cyc, refused=None)
            self._rollback(log)
            raise err from None
        self._rollback(log)  # pragma: no cover
        raise AssertionError("a batch refused as a whole was accepted post by post")  # pragma: no cover

    # ------------------------------------------------------------------ internals

    def _check_point(self, p: int) -> None:
        if not (isinstance(p, (int, np.integer)) and 0 <= p < len(self._names)):
            raise ValueError(f"no time point {p!r}")

    def _new_cid(self) -> int:
        c = self._next_cid
        self._next_cid += 1
        return c

    def _link(self, x: int, y: int, w: float, cid: int) -> int:
        """Put edge x -> y of weight w in the adjacency (no propagation); returns its id."""
        eid = self._next_eid
        self._next_eid += 1
        self._succ[x][eid] = (y, w)
        self._pred[y][eid] = (x, w)
        self._edges[eid] = (x, y, w, cid)
        return eid

    def _unlink(self, eid: int) -> tuple[int, int, float, int]:
        x, y, w, cid = self._edges.pop(eid)
        del self._succ[x][eid]
        del self._pred[y][eid]
        return x, y, w, cid

    def _new_bounds(self, c: int, lb: float | None, ub: float | None) -> tuple[float, float]:
        """Checked new bounds of constraint ``c``; raises InconsistentError if ``lb > ub``."""
        rec = self._cons.get(c)
        if rec is None:
            raise KeyError(f"no constraint {c}")
        a, b, old_lb, old_ub = rec[:4]
        new_lb = old_lb if lb is None else _check_bound(lb, "lb")
        new_ub = old_ub if ub is None else _check_bound(ub, "ub")
        if a == ORIGIN and self._window[b] == c and not math.isfinite(new_lb):
            raise ValueError(f"{rec[4]}: a window needs a finite lower bound, got {new_lb}")
        if new_lb == INF or new_ub == -INF:
            raise ValueError(f"bounds [{new_lb}, {new_ub}] admit no time difference")
        if new_lb > new_ub + TOL:
            raise InconsistentError([rec[4]], [c], new_ub - new_lb)
        return new_lb, new_ub

    def _tighten(self, c: int, new_lb: float, new_ub: float, log: "Log") -> None:
        """New bounds for ``c``: the loosened side removed then re-added (cannot fail),
        the tightened side added (may raise Cycle) then its implied old edge removed."""
        rec = self._cons[c]
        a, b, old_lb, old_ub = rec[:4]
        log.edges.append(("bounds", c, old_lb, old_ub, rec[5], rec[6]))
        # per side: (slot, x, y, new weight, old weight); weight of a -> b is ub, of b -> a is -lb
        sides = [(5, a, b, new_ub, old_ub), (6, b, a, -new_lb, -old_lb)]
        for slot, x, y, w, old_w in sides:
            if w > old_w:
                if rec[slot] is not None:
                    self._delete(rec[slot], log)
                rec[slot] = self._insert(x, y, w, c, log) if w < INF else None
        for slot, x, y, w, old_w in sides:
            if w < old_w:
                old = rec[slot]
                rec[slot] = self._insert(x, y, w, c, log)
                if old is not None:
                    self._delete(old, log)
        rec[2], rec[3] = new_lb, new_ub

    def _post_windows(self, prepared: list[tuple[int, float, float]], log: "Log") -> None:
        """Windows changed together (see :meth:`post_windows`); raises NeedTrace on a negative cycle.

        Every tightened window edge ends or starts at the origin, so a new negative
        cycle passes through the origin: it shows as the origin's earliest time
        having to move, in one pass from all raised lower bounds together.
        """
        est, lst = self._est, self._lst
        raised: list[tuple[int, float]] = []  # (point, new lb)
        lowered: list[tuple[int, float]] = []  # (point, new ub)
        old_edges: list[int] = []
        for c, lb, ub in prepared:  # loosened sides first, one by one: cannot fail
            rec = self._cons[c]
            p, old_lb, old_ub = rec[1], rec[2], rec[3]
            log.edges.append(("bounds", c, old_lb, old_ub, rec[5], rec[6]))
            if ub > old_ub:
                if rec[5] is not None:
                    self._delete(rec[5], log)
                rec[5] = self._insert(ORIGIN, p, ub, c, log) if ub < INF else None
            if lb < old_lb:
                self._delete(rec[6], log)
                rec[6] = self._insert(p, ORIGIN, -lb, c, log)
        for c, lb, ub in prepared:  # then the tightened edges, propagated together below
            rec = self._cons[c]
            p, old_lb, old_ub = rec[1], rec[2], rec[3]
            if ub < old_ub:
                if rec[5] is not None:
                    old_edges.append(rec[5])
                rec[5] = self._link(ORIGIN, p, ub, c)
                log.edges.append(("link", rec[5]))
                lowered.append((p, ub))
            if lb > old_lb:
                old_edges.append(rec[6])
                rec[6] = self._link(p, ORIGIN, -lb, c)
                log.edges.append(("link", rec[6]))
                raised.append((p, lb))
            rec[2], rec[3] = lb, ub
        tol = TOL
        queue: deque[int] = deque()
        log_e = log.est.append
        for p, lb in raised:
            if lb > est[p] + tol:
                log_e(p)
                log_e(est[p])
                est[p] = lb
                queue.append(p)
        self._drain_earliest(queue, ORIGIN, log.est)
        log_l = log.lst.append
        for p, ub in lowered:
            if est[p] > ub + tol:
                raise NeedTrace
            if ub < lst[p] - tol:
                log_l(p)
                log_l(lst[p])
                lst[p] = ub
                queue.append(p)
        self._drain_latest(queue, log.lst)
        for eid in old_edges:
            self._delete(eid, log)
