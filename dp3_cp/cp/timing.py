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
the other way when that closes a cycle of positive length, which the network
refuses), the earliest times pushed forward after each; the
times at the end are a schedule at once. When a pair closes a cycle both ways
(earlier decisions between the same two rigs left no way), the latest of those
is turned and the pass starts again (at most ``RESTARTS`` times).

The meeting pairs come from shapely (one STRtree query); the precedences live in
the package's incremental STN (:class:`dp3_cp.stn.STN`: earliest times kept by a
worklist Bellman-Ford, a refused constraint undone and its cycle named), so a
pair decision that would close a cycle is refused and tried the other way.
Nothing in the stack schedules fixed routes under pairwise order decisions.

Units: seconds.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np

from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle
from ..realise import RigSchedule, Visit
from .arcs import Arcs, Option
from .conflicts import add_polygons, meeting_spans
from .model import Item
from .space import Space
from ..stn import ORIGIN, STN, TOL, InconsistentError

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
    #: item ends): (rig, hole), most backward first; reported with a cycle of routes and piles, and
    #: with the schedules (each one a wait of the pile's rig)
    backward: list[tuple[str, str]] = field(default_factory=list)
    #: the cycle is one of the rigs' legs and the pile rule alone: no times at all exist for these
    #: routes (every schedule, CP-SAT's too, keeps those precedences)
    fixed_cycle: bool = False
    #: the pair of items no order of which works, as (rig, hole) of each (the hole it stands on or
    #: drives to; the start or park pose's rig with hole "")
    conflict: list[tuple[str, str]] = field(default_factory=list)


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
    hole_at: dict[Item, str] = {}  # the hole a move drives to, or a stand stands on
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

        def stand(it: Item, u: tuple, a: float, v: tuple | None, b: float, ep: Endpoint) -> None:
            span[it] = _Span(r, u, a, v, b)
            add_polygons(geoms, owner, item_of, win, ri, it, [oracle.footprint(ep, r)], [None])
        stand(Item("start", r), SOURCE, 0.0, (r, 0) if n else None, 0.0, Endpoint.start(r))
        touches.append((Item("start", r), space.pose_piles.get((r, "start"), frozenset())))
        for k, o in enumerate(legs):
            it = Item("move", arcs.scope(r, o.origin, o.dest), o.name)
            hole_at[it] = o.dest.ref if o.dest.is_hole else ""
            span[it] = _Span(r, (r, k), 0.0, (r, k), dur[r][k])
            times = np.asarray(o.transition.sweep_times, dtype=float).reshape(-1, 2)
            add_polygons(geoms, owner, item_of, win, ri, it, list(o.transition.sweeps), [tuple(w) for w in times])
            touches.append((it, o.touches))
            if o.dest.is_hole:
                d = Item("dwell", o.dest.ref, o.dest.heading)
                hole_at[d] = o.dest.ref
                stand(d, (r, k), dur[r][k], (r, k + 1), 0.0, o.dest)
                touches.append((d, arcs.dwell_touches[arcs.group_of[r]].get((o.dest.ref, o.dest.heading),
                                                                             frozenset())))
        if n and legs[-1].dest.kind == "park":
            stand(Item("park", r), (r, n - 1), dur[r][n - 1], None, 0.0, Endpoint.park(r))
    stn = STN()  # t_v - t_u >= w for every precedence; every point at or after time 0
    point: dict[tuple, int] = {SOURCE: ORIGIN}
    tags: dict[int, object] = {}  # constraint id -> the pile precedence it is (rig's item, hole)

    def pt(v: tuple) -> int:
        if v not in point:
            point[v] = stn.add_point(repr(v))
        return point[v]

    def precede(u: tuple, v: tuple, w: float, tag=None) -> None:
        c = stn.add_constraint(pt(u), pt(v), lb=w, label=f"{u} -> {v}")
        if tag is not None:
            tags[c] = tag

    for r, ds in dur.items():
        for k in range(len(ds)):
            pt((r, k))
            if k:
                precede((r, k - 1), (r, k), ds[k - 1] + dwell[r][k - 1])
    nowait = {v: stn.earliest(p) for v, p in point.items()}
    fixed: list[tuple[tuple, tuple, float, object]] = []  # the pile and drill-last precedences
    late: dict[tuple[str, str], float] = {}
    for it, hit in touches:
        sp = span[it]
        for h in hit if sp.v is not None else ():
            if h in dep_of and dep_of[h][0] != sp.rig:  # own piles: the route already avoids them
                # end(it) + PAD <= departure(h) + drill_off(h)
                fixed.append((sp.v, dep_of[h], sp.b - drill_off[h] + PAD_S, (it, h)))
                gap = nowait[dep_of[h]] + drill_off[h] - nowait[sp.v] - sp.b
                if gap < 0:
                    late[(sp.rig, h)] = min(gap, late.get((sp.rig, h), 0.0))
    last = set(instance.rules.drill_last)
    if last:
        mark = ("drill last",)
        for h, u in dep_of.items():
            lvl = drill_off[h] - instance.drill_time(h, instance.model_of(u[0]))  # drill start offset
            fixed.append((mark, u, -lvl, None) if h in last else (u, mark, lvl, None))
    groups: dict[tuple[Item, Item], list[tuple[_Span, _Span]]] = {}
    for key, (wa, wb) in meeting_spans(geoms, owner, item_of, win, stands=True).items():
        x, y = span[key[0]], span[key[1]]
        if x.rig != y.rig:  # one decision per pair of items: every piece of one before the other's
            groups.setdefault((key[0], key[1]), []).append((_piece(x, wa), _piece(y, wb)))
    pairs = [_Pair.of(pcs) for pcs in groups.values()]
    names = list(groups)
    for u, v, w, tag in fixed:
        try:
            precede(u, v, w, tag)
        except InconsistentError as err:  # routes and piles alone: no times can help, the routes must change
            on_cycle = [tags.get(c) if c is not None else tag for c in err.constraint_ids]
            piles = [x for x in on_cycle if x is not None]
            text = [f"route {lab}" if x is None else f"{x[0].kind} {x[0].a} {x[0].b} before the drill end of {x[1]}"
                    for x, lab in zip(on_cycle, err.cycle)]
            slack = {(span[it].rig, hole): nowait[dep_of[hole]] + drill_off[hole] - nowait[span[it].v] - span[it].b
                     for it, hole in piles}
            blocking = sorted(slack, key=slack.get)
            # the most backward pile of the cycle as a conflict: the touching item's rig and the hole it
            # drives to or stands on ("" a park leg or stand), and the pile's rig and hole
            it, hole = min(piles, key=lambda x: slack[(span[x[0]].rig, x[1])]) if piles else (None, "")
            conflict = [(span[it].rig, hole_at.get(it, "")), (dep_of[hole][0], hole)] if it is not None else []
            return Timed(None, _ttc(nowait, dur), None, len(groups), 0, text, blocking,
                         sorted(late, key=late.get), fixed_cycle=True, conflict=conflict)
    prefer: set[int] = set()  # pairs whose way is turned against the times (after a dead end)
    flips = 0
    for _ in range(RESTARTS + 1):
        done, dead, order = _decide(stn, point, pairs, prefer)
        if dead is None:
            break
        # a dead end: turn the latest decision between the same two rigs not turned yet, start again
        rigs = {pairs[dead].x.rig, pairs[dead].y.rig}
        back = [k for k in reversed(order) if k not in prefer and {pairs[k].x.rig, pairs[k].y.rig} == rigs]
        if not back:
            break
        prefer.add(back[0])
        flips += 1
    if dead is not None:
        a, b = names[dead]
        pair = pairs[dead]
        # a motion that touches the pile of the hole the other rig stands on: routed around it, the
        # pair may go either way
        hole_of = {it: it.a for it in (a, b) if it.kind == "dwell"}
        blocking = [(span[m].rig, hole_of[d]) for m, d in ((a, b), (b, a))
                    if d in hole_of and m.kind == "move" and hole_of[d] in dict(touches).get(m, ())]
        return Timed(None, _ttc(nowait, dur), None, len(groups), flips,
                     [f"{a.kind} {a.a} {a.b} ({pair.x.rig}) and {b.kind} {b.a} {b.b} ({pair.y.rig}): "
                      "either order closes a cycle"], blocking,
                     conflict=[(pair.x.rig, hole_at.get(a, "")), (pair.y.rig, hole_at.get(b, ""))])
    t = {v: done.earliest(p) for v, p in point.items()}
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
    return Timed(out, nowait_ttc, ttc, len(groups), flips, backward=sorted(late, key=late.get))


def _piece(sp: _Span, w) -> _Span:
    """The stretch ``w`` (s from the start of a motion) of a motion item; a stand whole."""
    if w is None:
        return sp
    return _Span(sp.rig, sp.u, sp.a + float(w[0]), sp.u, sp.a + float(w[1]))


@dataclass(frozen=True)
class _Pair:
    """Two items of different rigs that meet, as one decision: ``x`` and ``y`` their spans (rig and
    nodes), ``ax``/``ay`` their earliest piece's start after the departure node (s), and the lags
    that put every piece of one before every meeting piece of the other: ``t[y.u] >= t[x.v] + xy``
    (x first), ``t[x.u] >= t[y.v] + yx`` (y first). All pieces of an item share its nodes, so the
    tightest piece alone decides (the others' precedences are implied)."""

    x: _Span
    y: _Span
    ax: float
    ay: float
    xy: float
    yx: float

    @staticmethod
    def of(pieces: list[tuple[_Span, _Span]]) -> "_Pair":
        return _Pair(pieces[0][0], pieces[0][1], min(x.a for x, _ in pieces), min(y.a for _, y in pieces),
                     max(x.b - y.a for x, y in pieces) + PAD_S, max(y.b - x.a for x, y in pieces) + PAD_S)


def _decide(stn0: STN, point: dict, pairs: list[_Pair], prefer: set[int]) -> tuple[STN, int | None, list[int]]:
    """The greedy pass (see module docstring) on a copy of ``stn0`` (the fixed precedences; not
    changed): pairs in ``prefer`` first try the way against the times. Returns the network with the
    decisions, the pair that closed a cycle either way (None: all decided) and the decided pairs in
    order."""
    stn = stn0.copy()

    def starts(p: _Pair) -> tuple[float, float]:  # the earliest current start (s) of each item
        return stn.earliest(point[p.x.u]) + p.ax, stn.earliest(point[p.y.u]) + p.ay

    heap = [(min(starts(p)), k) for k, p in enumerate(pairs)]
    heapq.heapify(heap)
    order: list[int] = []
    while heap:
        was, k = heapq.heappop(heap)
        p = pairs[k]
        sx, sy = starts(p)
        if min(sx, sy) > was + TOL:
            heapq.heappush(heap, (min(sx, sy), k))
            continue
        ways = [(p.x.v, p.y.u, p.xy), (p.y.v, p.x.u, p.yx)]
        if (sx > sy) != (k in prefer):
            ways.reverse()
        for v, u, lag in ways:
            if v is None:
                continue
            try:  # every piece of the first over before the second's start
                stn.add_constraint(point[v], point[u], lb=lag)
            except InconsistentError:
                continue
            order.append(k)
            break
        else:
            return stn, k, order
    return stn, None, order


def _ttc(t: dict, dur: dict) -> float:
    return max((t[(r, len(d) - 1)] + d[-1] for r, d in dur.items() if d), default=0.0)
