"""Times for fixed routes without CP-SAT: a precedence graph and its longest paths.

Given every rig's route (holes in order, the option driven into each, the park
option), the only decisions left are the order in time of the pairs of items of
different rigs that meet in space (found on the oracle's geometry by
:func:`.conflicts.meeting_spans`, motions piece by piece). Every precedence reads
``t[v] >= t[u] + w`` over the departure times of the rigs' legs: a rig's legs in
order with their durations and dwell, the pile rule (a motion or a stand
touching hole k's pile ends before k's drilling ends) and the ``drill_last``
rules. When routes and piles alone hold a cycle of positive length no times can
help: it is reported with the holes and rigs concerned (for re-routing). Else
the pairs are decided one by one in the order of their current earliest start,
each the way the current times say (the item that can start first goes first;
the other way when that closes a cycle of positive length, found as times that
never settle), the earliest times pushed forward after each (a worklist); the
times at the end are a schedule at once. When a pair closes a cycle both ways
(earlier decisions between the same two rigs left no way), the latest of those
is turned and the pass starts again (at most ``RESTARTS`` times).

The meeting pairs come from shapely (one STRtree query); the longest paths of the
fixed precedences are a Bellman-Ford vectorised with numpy that also names a
positive cycle (networkx's ``find_negative_cycle`` fails, "detected but not
found", on some of these graphs); the incremental push is a plain worklist.
Nothing in the stack schedules fixed routes under pairwise order decisions.

Units: seconds.
"""
from __future__ import annotations

import heapq
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle
from ..realise import RigSchedule, Visit
from .arcs import Arcs, Option
from .conflicts import meeting_spans
from .model import Item
from .space import Space

RESTARTS = 30  #: greedy passes started again at most, each with one more decision turned
PAD_S = 0.05  #: slack (s) between two items kept apart in time, and before a pile's drill end
SOURCE = ("time 0",)


@dataclass
class Timed:
    """Earliest-time schedules of fixed routes (None when a cycle could not be broken), their
    no-wait TTC and TTC (s), pair decisions, reversed decisions and the cycle left (readable)."""

    schedules: list[RigSchedule] | None
    nowait_ttc_s: float
    ttc_s: float | None
    pairs: int
    flips: int
    cycle: list[str] = field(default_factory=list)
    #: the pile precedences of that cycle: (rig whose motion or stand touches, hole), most backward
    #: first (the hole's no-wait drill end earliest against the touching item's no-wait end)
    blocking: list[tuple[str, str]] = field(default_factory=list)
    #: every pile precedence that the no-wait times break (the pile exists before the touching
    #: item ends): (rig, hole), most backward first; reported with a cycle of routes and piles
    backward: list[tuple[str, str]] = field(default_factory=list)
    #: the cycle is one of the rigs' legs and the pile rule alone: no times at all exist for these
    #: routes (every schedule, CP-SAT's too, keeps those precedences)
    fixed_cycle: bool = False


@dataclass(frozen=True)
class _Span:
    """Where an item sits in time: from departure node ``u`` + ``a`` to node ``v`` + ``b`` (s);
    ``v`` None: occupied for ever (a rig standing on its park pose)."""

    rig: str
    u: tuple
    a: float
    v: tuple | None
    b: float


def time_routes(instance: Instance, oracle: MotionOracle, arcs: Arcs, space: Space,
                routes: dict[str, tuple[list[str], list[Option], Option | None]]) -> Timed:
    """Earliest times for ``routes`` (rig -> holes in order, the option into each, the park option)
    that keep every meeting pair apart, every pile untouched and the drill-last rules (see module
    docstring). Node ``(r, k)`` is the departure of rig r's leg k (k = len(holes): its park leg)."""
    dur: dict[str, list[float]] = {}
    dwell: dict[str, list[float]] = {}
    drill_off: dict[str, float] = {}  # hole -> from the departure of its leg to its drill end (s)
    dep_of: dict[str, tuple] = {}
    span: dict[Item, _Span] = {}
    geoms, owner, item_of, win = [], [], [], []
    touches: list[tuple[Item, frozenset[str]]] = []
    for ri, rig in enumerate(instance.rigs):
        r = rig.id
        seq, opts, park = routes.get(r, ([], [], None))
        model = instance.model_of(r)
        legs = list(opts) + ([park] if park is not None else [])
        if not seq and park is None and arcs.direct[r] is not None:
            legs = [arcs.direct[r]]
        dur[r] = [o.transition.duration_s for o in legs]
        dwell[r] = [model.level_s + instance.drill_time(h, model) + model.delevel_s for h in seq]
        for k, h in enumerate(seq):
            drill_off[h] = dur[r][k] + model.level_s + instance.drill_time(h, model)
            dep_of[h] = (r, k)
        n = len(legs)
        stand = lambda it, u, a, v, b, ep: (span.__setitem__(it, _Span(r, u, a, v, b)),
                                            _add(geoms, owner, item_of, win, ri, it, [oracle.footprint(ep, r)], [None]))
        stand(Item("start", r), SOURCE, 0.0, (r, 0) if n else None, 0.0, Endpoint.start(r))
        touches.append((Item("start", r), space.pose_piles.get((r, "start"), frozenset())))
        for k, o in enumerate(legs):
            scope = arcs.group_of[r] if o.origin.is_hole and o.dest.is_hole else r
            it = Item("move", scope, o.name)
            span[it] = _Span(r, (r, k), 0.0, (r, k), dur[r][k])
            times = np.asarray(o.transition.sweep_times, dtype=float).reshape(-1, 2)
            _add(geoms, owner, item_of, win, ri, it, list(o.transition.sweeps), [tuple(w) for w in times])
            touches.append((it, o.touches))
            if o.dest.is_hole:
                d = Item("dwell", o.dest.ref, o.dest.heading)
                stand(d, (r, k), dur[r][k], (r, k + 1), 0.0, o.dest)
                touches.append((d, arcs.dwell_touches[arcs.group_of[r]].get((o.dest.ref, o.dest.heading),
                                                                             frozenset())))
        if n and legs[-1].dest.kind == "park":
            stand(Item("park", r), (r, n - 1), dur[r][n - 1], None, 0.0, Endpoint.park(r))
    nodes: dict[tuple, int] = {SOURCE: 0}
    base: list[tuple[int, int, int, object]] = []  # (from, to, weight ms, tag) of the fixed precedences

    def node(v: tuple) -> int:
        return nodes.setdefault(v, len(nodes))

    def edge(u, v, w, tag=None):
        base.append((node(u), node(v), _ms(w), tag))

    for r, ds in dur.items():
        for k in range(len(ds)):
            edge(SOURCE, (r, k), 0.0)
            if k:
                edge((r, k - 1), (r, k), ds[k - 1] + dwell[r][k - 1])
    nowait = _times(nodes, _longest(len(nodes), _arrays(base))[0])
    late: dict[tuple[str, str], float] = {}
    for it, hit in touches:
        sp = span[it]
        for h in hit if sp.v is not None else ():
            if h in dep_of and dep_of[h][0] != sp.rig:  # own piles: the route already avoids them
                # end(it) + PAD <= departure(h) + drill_off(h)
                edge(sp.v, dep_of[h], sp.b - drill_off[h] + PAD_S, tag=("pile", it, h))
                gap = nowait[dep_of[h]] + drill_off[h] - nowait[sp.v] - sp.b
                if gap < 0:
                    late[(sp.rig, h)] = min(gap, late.get((sp.rig, h), 0.0))
    last = set(instance.rules.drill_last)
    if last:
        mark = ("drill last",)
        for h, u in dep_of.items():
            lvl = drill_off[h] - instance.drill_time(h, instance.model_of(u[0]))  # drill start offset
            if h in last:
                edge(mark, u, -lvl)
            else:
                edge(u, mark, lvl)
    groups: dict[tuple[Item, Item], list[tuple[_Span, _Span]]] = {}
    for key, (wa, wb) in meeting_spans(geoms, owner, item_of, win, stands=True).items():
        x, y = span[key[0]], span[key[1]]
        if x.rig != y.rig:  # one decision per pair of items: every piece of one before the other's
            groups.setdefault((key[0], key[1]), []).append((_piece(x, wa), _piece(y, wb)))
    names = list(groups)
    src0, dst0, w0 = _arrays(base)
    t0, cyc = _longest(len(nodes), (src0, dst0, w0))
    if cyc is not None:  # routes and piles alone: no times can help, the routes must change
        inv = {v: k for k, v in nodes.items()}
        text, piles = [], []
        for j in _cycle_edges(cyc, src0, dst0, w0):
            tag = base[j][3]
            if isinstance(tag, tuple):
                _, it, hole = tag
                piles.append((it, hole))
                text.append(f"{it.kind} {it.a} {it.b} before the drill end of {hole}")
            else:
                text.append(f"route {inv[int(src0[j])]} -> {inv[int(dst0[j])]}")
        slack = {(span[it].rig, hole): nowait[dep_of[hole]] + drill_off[hole] - nowait[span[it].v] - span[it].b
                 for it, hole in piles}
        return Timed(None, _ttc(nowait, dur), None, len(groups), 0, text, sorted(slack, key=slack.get),
                     sorted(late, key=late.get), fixed_cycle=True)
    succ: list[list[tuple[int, int]]] = [[] for _ in nodes]
    for u, v, w in zip(src0.tolist(), dst0.tolist(), w0.tolist()):
        succ[u].append((v, w))
    pieces_of = list(groups.values())
    prefer: set[int] = set()  # pairs whose way is turned against the times (after a dead end)
    flips = 0
    for _ in range(RESTARTS + 1):
        t, dead, order = _decide(succ, t0.tolist(), nodes, pieces_of, prefer)
        if dead is None:
            break
        # a dead end: turn the latest decision between the same two rigs not turned yet, start again
        rigs = {pieces_of[dead][0][0].rig, pieces_of[dead][0][1].rig}
        back = [k for k in reversed(order) if k not in prefer
                and {pieces_of[k][0][0].rig, pieces_of[k][0][1].rig} == rigs]
        if not back:
            break
        prefer.add(back[0])
        flips += 1
    if dead is not None:
        a, b = names[dead]
        pcs = pieces_of[dead]
        # a motion that touches the pile of the hole the other rig stands on: routed around it, the
        # pair may go either way
        hole_of = {it: it.a for it in (a, b) if it.kind == "dwell"}
        blocking = [(span[m].rig, hole_of[d]) for m, d in ((a, b), (b, a))
                    if d in hole_of and m.kind == "move" and hole_of[d] in dict(touches).get(m, ())]
        return Timed(None, _ttc(nowait, dur), None, len(groups), flips,
                     [f"{a.kind} {a.a} {a.b} ({pcs[0][0].rig}) and {b.kind} {b.a} {b.b} ({pcs[0][1].rig}): "
                      "either order closes a cycle"], blocking)
    t = np.array(t, dtype=np.int64)
    t = _times(nodes, t)
    out = []
    nowait_ttc, ttc = 0.0, 0.0
    for rig in instance.rigs:
        r = rig.id
        seq, opts, park = routes.get(r, ([], [], None))
        visits = tuple(Visit(hole, o.dest.heading, t[(r, k)], t[(r, k)] + dur[r][k], transition=o.transition)
                       for k, (hole, o) in enumerate(zip(seq, opts)))
        n = len(dur[r])
        if n:
            nowait_ttc = max(nowait_ttc, nowait[(r, n - 1)] + dur[r][n - 1])
            ttc = max(ttc, t[(r, n - 1)] + dur[r][n - 1])
        park_tr = park.transition if park is not None else (arcs.direct[r].transition if n and not seq else None)
        out.append(RigSchedule(r, visits, t.get((r, len(seq)), 0.0), park_tr))
    return Timed(out, nowait_ttc, ttc, len(groups), flips)


def _add(geoms, owner, item_of, win, ri, item, polys, wins) -> None:
    geoms += polys
    win += wins
    owner += [ri] * len(polys)
    item_of += [item] * len(polys)


def _piece(sp: _Span, w) -> _Span:
    """The stretch ``w`` (s from the start of a motion) of a motion item; a stand whole."""
    if w is None:
        return sp
    return _Span(sp.rig, sp.u, sp.a + float(w[0]), sp.u, sp.a + float(w[1]))


def _start(t: dict, sp: _Span) -> float:
    return t[sp.u] + sp.a


def _decide(succ0: list[list[tuple[int, int]]], t: list[int], nodes: dict, pieces_of: list,
            prefer: set[int]) -> tuple[list[int], int | None, list[int]]:
    """The greedy pass (see module docstring) from earliest times ``t`` (ms, fixed precedences
    ``succ0``, not changed): pairs in ``prefer`` first try the way against the times. Returns the
    times, the pair that closed a cycle either way (None: all decided) and the decided pairs in order."""
    succ = [list(x) for x in succ0]
    heap = [(_key(t, nodes, pcs), k) for k, pcs in enumerate(pieces_of)]
    heapq.heapify(heap)
    order: list[int] = []
    while heap:
        key, k = heapq.heappop(heap)
        pcs = pieces_of[k]
        now = _key(t, nodes, pcs)
        if now > key:
            heapq.heappush(heap, (now, k))
            continue
        sx = min(t[nodes[x.u]] + _ms(x.a) for x, _ in pcs)
        sy = min(t[nodes[y.u]] + _ms(y.a) for _, y in pcs)
        ways = [pcs, [(y, x) for x, y in pcs]]
        if (sx > sy) != (k in prefer):
            ways.reverse()
        for way in ways:
            if any(f.v is None for f, _ in way):
                continue
            new = [(nodes[f.v], nodes[sec.u], _ms(f.b - sec.a + PAD_S)) for f, sec in way]
            if _add_edges(succ, t, new):
                order.append(k)
                break
        else:
            return t, k, order
    return t, None, order


def _key(t: list[int], nodes: dict, pieces) -> int:
    """The earliest current start (ms) of either item of a pair."""
    return min(min(t[nodes[x.u]] + _ms(x.a), t[nodes[y.u]] + _ms(y.a)) for x, y in pieces)


def _add_edges(succ: list[list[tuple[int, int]]], t: list[int], new: list[tuple[int, int, int]]) -> bool:
    """Add precedences ``new`` (from, to, ms) and push the earliest times ``t`` (ms) forward along
    ``succ`` (a first-in first-out worklist, as in Bellman-Ford); undo both and return False when
    that does not settle (a cycle of positive length: some node updated as often as there are
    nodes, the Bellman-Ford bound)."""
    old: dict[int, int] = {}
    count: dict[int, int] = {}
    work: deque[int] = deque()
    for u, v, w in new:
        succ[u].append((v, w))
        if t[u] + w > t[v]:
            old.setdefault(v, t[v])
            t[v] = t[u] + w
            work.append(v)
    while work:
        u = work.popleft()
        c = count[u] = count.get(u, 0) + 1
        if c >= len(t):
            for v, tv in old.items():
                t[v] = tv
            for u2, v2, w2 in new:
                succ[u2].remove((v2, w2))
            return False
        tu = t[u]
        for v, w in succ[u]:
            if tu + w > t[v]:
                old.setdefault(v, t[v])
                t[v] = tu + w
                work.append(v)
    return True


def _arrays(edges) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    e = np.array([x[:3] for x in edges], dtype=np.int64).reshape(-1, 3)
    return e[:, 0], e[:, 1], e[:, 2]


def _times(nodes: dict, t: np.ndarray) -> dict:
    """Node -> time (s) from a longest-path array in ms."""
    return {v: t[k] / 1000.0 for v, k in nodes.items()}


def _ttc(t: dict, dur: dict) -> float:
    return max((t[(r, len(d) - 1)] + d[-1] for r, d in dur.items() if d), default=0.0)


def _ms(w: float) -> int:
    """A precedence weight (s) in whole milliseconds, rounded up (exact sums for the cycle test)."""
    return int(np.ceil(w * 1000.0 - 1e-6))


def _longest(n: int, edges) -> tuple[np.ndarray, list[int] | None]:
    """Longest path lengths (ms) from node 0 over ``edges`` (from, to, weight ms arrays; a cycle of
    non-positive length is allowed), or the nodes of a cycle of positive length, in order.

    Bellman-Ford vectorised over the edges with numpy, written here because the loop re-solves
    after every reversed decision (networkx's per-call graph copies cost ~0.1 s each on bench300,
    and its ``find_negative_cycle`` fails, "detected but not found", on some of these graphs)."""
    src, dst, w = edges
    lo = np.iinfo(np.int64).min // 4
    t = np.full(n, lo, dtype=np.int64)
    t[0] = 0
    pred = np.full(n, -1, dtype=np.int64)
    changed = np.zeros(0, dtype=np.int64)
    for _ in range(n):
        cand = np.where(t[src] > lo, t[src] + w, lo)
        best = np.full(n, lo, dtype=np.int64)
        np.maximum.at(best, dst, cand)
        changed = np.nonzero(best > t)[0]
        if not len(changed):
            return t, None
        gives = (cand == best[dst]) & (best[dst] > t[dst])  # edges that give a node its new value
        pred[dst[gives]] = src[gives]
        t = np.maximum(t, best)
    v = int(changed[0])
    for _ in range(n):  # walk back into the cycle
        v = int(pred[v])
    cyc, u = [v], int(pred[v])
    while u != v:
        cyc.append(u)
        u = int(pred[u])
    cyc.reverse()  # each node now the predecessor of the next
    return t, cyc


def _cycle_edges(cyc: list[int], src, dst, w) -> list[int]:
    """For each step of a node cycle, the index of its heaviest edge."""
    out = []
    for a, b in zip(cyc, cyc[1:] + cyc[:1]):
        js = np.nonzero((src == a) & (dst == b))[0]
        out.append(int(js[np.argmax(w[js])]))
    return out
