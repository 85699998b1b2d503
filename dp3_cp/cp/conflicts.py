"""Space-time conflicts between the rigs of a solution, found on the oracle's geometry.

Each route is cut into occupancy items (:func:`.solution.items_of`): the start
stand, per hole the motion towards it (its sweep polygons at their times, then
the destination footprint until the model's arrival time) and the stand on the
hole, the park leg and the park stand. Two items of different rigs conflict
when a polygon of one meets a polygon of the other while both are occupied;
one vectorised STRtree query finds all such pairs. The check is conservative
(sweeps are convex covers), and each conflict becomes a :class:`~.model.Cut`
that the next lazy iteration posts.

With the routes pinned (the first stages of the lazy loop) the items each rig
may use are known before solving: :func:`route_cuts` pairs every item of one
rig with every item of another whose geometry meets, whatever the times (one
bulk STRtree query), so that CP-SAT's re-timing cannot create a conflict the
cuts do not already exclude and the stage's first solution verifies.

Violations the verifier reports that this check did not see are turned into
cuts too (:func:`cuts_from_violations`): a rig overlap at time t yields cuts
between the items of both rigs active at t, a pile hit a cut keeping that item
before the hole's drilling ends, anything else on a move a ban of its option.
"""
from __future__ import annotations

import re

import numpy as np
import shapely
from shapely.strtree import STRtree

from ..motion.api import Endpoint, MotionOracle
from . import scaling
from .model import Ban, Cut, Item, PileCut, PlanModel
from .solution import Solution, items_of

EPS_S = 1e-6


def _item_polys(pm: PlanModel, oracle: MotionOracle, rig: str, item: Item, t0: float, t1: float, opt):
    if item.kind == "start":
        return [(oracle.footprint(Endpoint.start(rig), rig), t0, t1)]
    if item.kind == "park":
        return [(oracle.footprint(Endpoint.park(rig), rig), t0, t1)]
    if item.kind == "dwell":
        return [(oracle.footprint(Endpoint.hole(item.a, int(item.b)), rig), t0, t1)]
    tr = opt.transition
    out = [(poly, t0 + float(a), t0 + float(b)) for poly, (a, b) in zip(tr.sweeps, np.asarray(tr.sweep_times))]
    out.append((oracle.footprint(tr.dest, rig), t0 + tr.duration_s, t1))
    return out


def find_conflicts(pm: PlanModel, oracle: MotionOracle, sol: Solution) -> list[Cut]:
    """Cuts for every pair of items of different rigs that meet in space while both occupied."""
    geoms, rig_of, item_of, t0s, t1s = [], [], [], [], []
    for ri, (r, route) in enumerate(sol.routes.items()):
        for item, t0, t1, opt in items_of(pm, route):
            for poly, a, b in _item_polys(pm, oracle, r, item, t0, t1, opt):
                geoms.append(poly)
                rig_of.append(ri)
                item_of.append(item)
                t0s.append(a)
                t1s.append(b)
    if not geoms:
        return []
    g = np.array(geoms, dtype=object)
    tree = STRtree(g)
    left, right = tree.query(g, predicate="intersects")
    rig_a = np.array(rig_of)
    t0 = np.array(t0s)
    t1 = np.array(t1s)
    keep = (left < right) & (rig_a[left] != rig_a[right])
    keep &= (t0[left] <= t1[right] + EPS_S) & (t0[right] <= t1[left] + EPS_S)
    cuts = []
    seen = set()
    polys_of: dict[Item, list] = {}
    rig_name = list(sol.routes)
    for k, it in enumerate(item_of):
        polys_of.setdefault(it, []).append(geoms[k])
    pairs = []
    for p, q in zip(left[keep].tolist(), right[keep].tolist()):
        pairs.append((item_of[p], rig_name[rig_of[p]], item_of[q], rig_name[rig_of[q]]))
    for a, ra, b, rb in list(dict.fromkeys(pairs)):
        for x, y in [(a, b), *((s, b) for s in _siblings(pm, oracle, a, ra, polys_of[b])),
                     *((a, s) for s in _siblings(pm, oracle, b, rb, polys_of[a]))]:
            key = (x, y) if (x.kind, x.a, str(x.b)) <= (y.kind, y.a, str(y.b)) else (y, x)
            if key not in seen:
                seen.add(key)
                cuts.append(Cut(*key))
    return cuts


def _route_items(pm: PlanModel, fixed: dict[str, int]) -> dict[str, list[Item]]:
    """Per rig, every occupancy item it may use on its pinned route (``fixed``: model variable name
    -> value, the arcs of the route at 1): start and park stands, every dwell heading of its holes,
    every option of its arcs; with headings and options fixed too (any ``o_`` name in ``fixed``),
    only the ones at 1."""
    exact = any(k.startswith("o_") for k in fixed)

    def on(name: str) -> bool:
        return fixed.get(name) == 1 if exact else fixed.get(name, 1) == 1

    by_arc: dict[tuple[str, str, str], list[str]] = {}
    for (scope, name), opt in pm.option.items():
        o = opt.origin.ref if opt.origin.is_hole else "start"
        d = opt.dest.ref if opt.dest.is_hole else "park"
        by_arc.setdefault((scope, o, d), []).append(name)
    out: dict[str, list[Item]] = {}
    for rig in pm.instance.rigs:
        r = rig.id
        items = [Item("start", r), Item("park", r)]
        for (rr, a, b), v in pm.x.items():
            if rr != r or fixed.get(v.name) != 1:
                continue
            if a == "start" and b == "park":
                if not pm.stays[r]:
                    items.append(Item("direct", r))
                continue
            scope = pm.arcs.group_of[r] if a != "start" and b != "park" else r
            for name in by_arc.get((scope, a, b), ()):
                if on(pm.o[(scope, name)].name):
                    items.append(Item("move", scope, name))
            if b != "park":
                items += [Item("dwell", b, hb) for (j, hb), hv in pm.h.items()
                          if j == b and on(hv.name)]
        out[r] = items
    return out


def route_cuts(pm: PlanModel, oracle: MotionOracle, fixed: dict[str, int]) -> list[Cut]:
    """Cuts for every pair of items of different rigs on their pinned routes whose polygons meet
    (see module docstring); dwell against dwell is left to the model's eager coordination.

    Against a stand (start, park, dwell) a motion is kept apart over the stretch of its sweep
    pieces that meet the stand (from the first such piece's start to the last one's end, rounded
    outwards to model units); two motions piece by piece (each pair of pieces that meet), so that
    two rigs may drive one behind the other along the same lane."""
    geoms, owner, item_of, win = [], [], [], []
    for ri, (r, items) in enumerate(_route_items(pm, fixed).items()):
        for item in items:
            if item.kind in ("move", "direct"):
                opt = pm.option[(item.a, str(item.b))] if item.kind == "move" else pm.arcs.direct[r]
                tr = opt.transition
                times = np.asarray(tr.sweep_times, dtype=float).reshape(-1, 2)
                polys = list(tr.sweeps)
                wins = [(scaling.down(a), scaling.up(b)) for a, b in times]
            elif item.kind == "dwell":
                polys, wins = [oracle.footprint(Endpoint.hole(item.a, int(item.b)), r)], [None]
            else:
                ep = Endpoint.start(r) if item.kind == "start" else Endpoint.park(r)
                polys, wins = [oracle.footprint(ep, r)], [None]
            add_polygons(geoms, owner, item_of, win, ri, item, polys, wins)
    spans = meeting_spans(geoms, owner, item_of, win)
    return [Cut(k[0], k[1], wa, wb) for k, (wa, wb) in spans.items()]


def add_polygons(geoms: list, owner: list[int], item_of: list, win: list, ri: int, item, polys: list,
                 wins: list) -> None:
    """Append ``polys`` of ``item`` (owner ``ri``, windows ``wins``) to the parallel lists that
    :func:`meeting_spans` reads."""
    geoms += polys
    win += wins
    owner += [ri] * len(polys)
    item_of += [item] * len(polys)


QUERY_BLOCK = 1024  #: polygons whose bounding boxes :func:`meeting_spans` queries at once


def meeting_spans(geoms: list, owner: list[int], item_of: list, win: list, *, stands: bool = False
                  ) -> dict[tuple, list]:
    """Pairs of items of different owners whose polygons meet, with the stretch of each that meets.

    ``geoms[k]``: a polygon of item ``item_of[k]`` of owner ``owner[k]``, occupied over window
    ``win[k]`` (start, end, relative to the item, any time unit) or None (a stand: the whole item).
    Returns ``{(a, b): [span_a, span_b]}`` for a motion against a stand (the hull of the windows of
    the pieces that meet; None for the stand) and ``{(a, b, w_a, w_b): [w_a, w_b]}`` for two
    motions, piece by piece (so rigs may follow each other down a lane); ``a`` orders before ``b``
    by (kind, a, b). Stand against stand pairs only with ``stands``. STRtree queries of the bounding
    boxes, in blocks of ``QUERY_BLOCK`` polygons; the polygons tested only for the pairs of different
    owners (most boxes that meet are one rig's consecutive pieces), in the query's order."""
    if not geoms:
        return {}
    g = np.array(geoms, dtype=object)
    tree, own = STRtree(g), np.array(owner)
    pairs = []
    for k in range(0, len(g), QUERY_BLOCK):  # blocks of the query's own order (its memory bounded)
        left, right = tree.query(g[k:k + QUERY_BLOCK])
        left += k
        keep = (left < right) & (own[left] != own[right])
        left, right = left[keep], right[keep]
        tested = g[np.unique(left)]
        shapely.prepare(tested)  # (in place: undone after, so that the sweeps the plan keeps hold no index)
        meet = shapely.intersects(g[left], g[right])
        shapely.destroy_prepared(tested)
        pairs += zip(left[meet].tolist(), right[meet].tolist())
    spans: dict[tuple, list] = {}
    for p, q in pairs:
        a, b = item_of[p], item_of[q]
        if not stands and a.kind == "dwell" and b.kind == "dwell":
            continue
        if (a.kind, a.a, str(a.b)) > (b.kind, b.a, str(b.b)):
            p, q, a, b = q, p, b, a
        if win[p] is not None and win[q] is not None:  # motion against motion: this pair of pieces
            spans[(a, b, win[p], win[q])] = [win[p], win[q]]
            continue
        sp = spans.setdefault((a, b), [None, None])
        sp[0] = _widen(sp[0], win[p])
        sp[1] = _widen(sp[1], win[q])
    return spans


def _widen(span: tuple[int, int] | None, w: tuple[int, int] | None) -> tuple[int, int] | None:
    """The hull of two windows; an item's windows are all None (a stand: the whole item) or all
    set (a motion), so a None ``span`` (nothing yet) simply takes ``w``."""
    if w is None:
        return None
    if span is None:
        return w
    return (min(span[0], w[0]), max(span[1], w[1]))


def _siblings(pm: PlanModel, oracle: MotionOracle, item: Item, rig: str, others: list) -> list[Item]:
    """Items like ``item`` (the other headings of a stand, the other options between the same two
    places) whose polygons meet ``others``: a conflict found for one is cut for all at once."""
    other = shapely.union_all(others)
    out = []
    if item.kind == "dwell":
        for (j, b) in pm.h:
            if j == item.a and b != int(item.b):
                if oracle.footprint(Endpoint.hole(j, b), rig).intersects(other):
                    out.append(Item("dwell", j, b))
    elif item.kind == "move":
        opt = pm.option[(item.a, str(item.b))]
        for (scope, name), o in pm.option.items():
            if scope != item.a or name == item.b or o.origin.ref != opt.origin.ref or o.dest.ref != opt.dest.ref:
                continue
            if o.origin.kind != opt.origin.kind or o.dest.kind != opt.dest.kind:
                continue
            if any(poly.intersects(other) for poly in o.transition.sweeps):
                out.append(Item("move", scope, name))
    return out


def _active(pm: PlanModel, sol: Solution, rig: str, t: float, pad: float = 1.0) -> list[Item]:
    return [item for item, t0, t1, _ in items_of(pm, sol.routes[rig]) if t0 - pad <= t <= t1 + pad]


def cuts_from_violations(pm: PlanModel, sol: Solution, violations, plan_moves: dict[str, list]) -> list:
    """Cuts, pile cuts and bans for verifier violations (see module docstring).

    ``plan_moves[rig]`` lists, per leg index of the plan, the item of that leg (None for activities).
    """
    rig_ids = [r.id for r in pm.instance.rigs]
    target_ids = {t.id for t in pm.instance.targets}
    out: list = []
    for v in violations:
        rule = getattr(v, "rule", "")
        rig = getattr(v, "rig", None)
        t = getattr(v, "time", None)
        msg = str(getattr(v, "message", ""))
        if rig not in sol.routes:
            continue
        if rule == "rig-overlap" and t is not None:
            others = [r for r in rig_ids if r != rig and re.search(rf"\b{re.escape(r)}\b", msg)]
            for other in others:
                for a in _active(pm, sol, rig, t):
                    for b in _active(pm, sol, other, t):
                        out.append(Cut(a, b))
        elif rule == "pile" and t is not None:
            hit = [k for k in re.findall(r"[A-Za-z0-9_.-]+", msg) if k in target_ids]
            for a in _active(pm, sol, rig, t, pad=0.0):
                for k in hit:
                    out.append(PileCut(a, k))
        else:
            leg = getattr(v, "leg", None)
            items = plan_moves.get(rig, [])
            if leg is not None and 0 <= leg < len(items) and items[leg] is not None:
                if items[leg].kind in ("move",):
                    out.append(Ban(items[leg]))
    return out
