"""Stage 1, routing: allocation, order and approach heading of every hole as one
multi-rig makespan routing problem, solved by OR-Tools' routing library.

Nodes: one per hole (``heading_nodes=True``: one per (hole, allowed grid
heading), with a mandatory disjunction per hole so that exactly one of its
heading nodes is visited), and a start and an end node per rig (its start and
park poses). The transit of an arc is the fastest motion the
oracle's tables hold between the two endpoints (plus ``TOUCH_PENALTY_S`` per
pile it would touch, since such a motion may have to wait or detour) plus the
dwell at the destination (level + drill + de-level for the rig's model). A hole
pair the tables hold but without that heading pair is forbidden (the oracle
found no motion, or one far slower than the arc's best); a hole pair beyond the
tables' neighbour radius gets an estimate (``FAR_FACTOR`` x the straight line at
reverse speed plus two gear changes and ``FAR_EXTRA_S``; a park leg from a hole
the tables hold none from ``FAR_PARK_S`` more), confirmed by the oracle when a route
uses it (the caller's lazy loop forbids it when the oracle finds none,
:meth:`Router.forbid`). The objective is the global span of a time dimension
(the makespan, weight ``SPAN_WEIGHT``) plus the total transit; guided local
search improves the first solution until the time limit. Rules: ``forbid`` by
removing the rig from the hole's vehicle variables, heading limits by the
nodes themselves, ``drill_last`` by letting a drill-last node be followed only
by another one or the rig's end.

Why the routing library and not CP-SAT's circuits: on bench76 with the same
arc costs the routing library's makespan was 19 294 s after 10 s, where one
CP-SAT circuit per rig found no solution in 10 s (docs/PLANNER.md). CP-SAT keeps
the jobs it is good at: the bounds, the interval coordination and the
neighbourhood re-optimisation of :mod:`.improve`. Why one node per hole by
default: with a node per (hole, heading) and a disjunction per hole, guided
local search barely moves (22 247 s after 10 s on bench76), since most
relocations break heading consistency; the headings are chosen afterwards by
:meth:`Router.headings_along` and, exactly for the rig's own piles, by the
coordination's :func:`~.headings.route_dp`.

Units: model units (deciseconds, :mod:`.scaling`) inside, seconds outside.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from ..instance import Instance
from . import scaling
from .arcs import Arcs
from .warmstart import repaired, strips

TOUCH_PENALTY_S = 20.0  #: added per pile a table motion would touch (s)
PARK_TOUCH_S = 900.0  #: ... per pile a park leg would touch (every pile exists by then but the other
#: rigs' late ones)
FAR_EXTRA_S = 180.0  #: added to the straight-line estimate of a hole pair beyond the tables (s)
FAR_FACTOR = 1.5  #: ... whose straight line at reverse speed is stretched by this factor
FAR_PARK_S = 900.0  #: added to the estimate of a park leg from a hole the tables hold none from (s):
#: a rig ending amid its own piles may find no way out
SPAN_WEIGHT = 20  #: weight of the makespan against the total transit in the routing objective
BALANCE_WEIGHT = 50  #: weight of a rig's time past the balanced target (soft upper bound of its end time)
DROP_PENALTY = 10 ** 12  #: the cost of leaving a hole out (units; only while re-inserting a neighbourhood)
MAX_NODES = 2600  #: heading nodes at most (the transit matrix is dense); fewer headings per hole beyond


@dataclass
class Routes:
    """Per rig: the (hole, grid heading) visits in order; the routing's makespan estimate (s)."""

    visits: dict[str, list[tuple[str, int]]]
    makespan_s: float
    far: set[tuple[str, str, str]] = field(default_factory=set)  #: (group, i, j) hole pairs used off the tables

    def sequences(self) -> dict[str, list[str]]:
        return {r: [h for h, _ in v] for r, v in self.visits.items()}

    def headings(self) -> dict[str, int]:
        return {h: b for v in self.visits.values() for h, b in v}


class Router:
    """The routing model of an instance on the options of ``arcs`` (see module docstring).

    ``forbid(group, i, j)`` removes a hole pair for good (the oracle found no motion for a pair the
    routing used off the tables); ``set_cost`` overrides a hole pair's transit (s, e.g. with the
    motion the realisation really drove); ``ban`` takes a hole from a rig, ``precede(a, x)`` routes hole
    ``a`` no later than hole ``x``; ``relax`` forgets all of these repairs but the costs."""

    def __init__(self, instance: Instance, arcs: Arcs, heading_nodes: bool = False, max_nodes: int = MAX_NODES):
        self.instance, self.arcs = instance, arcs
        rigs = [r.id for r in instance.rigs]
        ids = [t.id for t in instance.targets]
        self.heading_nodes = heading_nodes
        per_hole = max(1, min(8, max_nodes // max(1, len(ids))))
        self.nodes: list[tuple[str, int]] = []
        for tid in ids:
            for b in self._best_headings(tid, per_hole) if heading_nodes else [-1]:
                self.nodes.append((tid, b))
        n = len(self.nodes)
        self.start_node = {r: n + 2 * k for k, r in enumerate(rigs)}
        self.end_node = {r: n + 2 * k + 1 for k, r in enumerate(rigs)}
        self.size = n + 2 * len(rigs)
        self.of_hole: dict[str, list[int]] = {}
        for k, (tid, _) in enumerate(self.nodes):
            self.of_hole.setdefault(tid, []).append(k)
        self.forbidden: set[tuple[str, str, str]] = set()  #: (rig group, hole i, hole j) pairs no motion joins
        self.banned: set[tuple[str, str]] = set()  #: (rig, hole) the routing may no longer pair
        self.forbidden_legs: set[tuple[str, str, str]] = set()  #: (rig, "start" or "park", hole)
        #: (a, x): hole a is drilled no later than hole x (x's pile would block every way out of a)
        self.before: set[tuple[str, str]] = set()
        self.cost_s: dict[tuple[str, str, str], float] = {}
        self._matrix: dict[str, np.ndarray] = {}

    def _best_headings(self, tid: str, k: int) -> list[int]:
        """The ``k`` allowed headings of hole ``tid`` with the most table options in and out."""
        heads = list(self.arcs.headings[tid])
        if len(heads) <= k:
            return heads
        count = {b: 0 for b in heads}
        for g in self.arcs.hole.values():
            for (i, j), opts in g.items():
                for o in opts:
                    if i == tid and o.origin.heading in count:
                        count[o.origin.heading] += 1
                    if j == tid and o.dest.heading in count:
                        count[o.dest.heading] += 1
        return sorted(sorted(heads, key=lambda b: -count[b])[:k])

    # -- the transit matrices ----------------------------------------------------------------
    def forbid(self, group: str, i: str, j: str) -> None:
        self.forbidden.add((group, i, j))
        self._matrix.pop(group, None)

    def forbid_leg(self, rig: str, hole: str, park: bool) -> None:
        """Forbid rig ``rig``'s start leg to ``hole`` (its park leg from it with ``park``)."""
        self.forbidden_legs.add((rig, "park" if park else "start", hole))
        self._matrix.pop(self.arcs.group_of[rig], None)

    def ban(self, rig: str, hole: str) -> bool:
        """Take hole ``hole`` away from rig ``rig`` (not when no other rig could drill it)."""
        others = [r.id for r in self.instance.rigs if r.id != rig and (r.id, hole) not in self.banned
                  and self.instance.may_drill(r.id, hole)]
        if not others:
            return False
        self.banned.add((rig, hole))
        return True

    def precede(self, a: str, x: str) -> bool:
        """Route hole ``a`` no later than hole ``x`` (on the time dimension, whichever rigs drill them);
        False when that was asked before."""
        if (a, x) in self.before or a == x:
            return False
        self.before.add((a, x))
        return True

    def relax(self) -> bool:
        """Forget every repair (forbidden pairs and legs, bans, precedences); whether there was any."""
        had = bool(self.forbidden or self.forbidden_legs or self.banned or self.before)
        self.forbidden.clear()
        self.forbidden_legs.clear()
        self.banned.clear()
        self.before.clear()
        self._matrix.clear()
        return had

    def set_cost(self, group: str, i: str, j: str, seconds: float) -> None:
        self.cost_s[(group, i, j)] = seconds
        self._matrix.pop(group, None)

    def capacity_u(self) -> int:
        """The time dimension's capacity (units): every dwell and a generous motion allowance."""
        inst = self.instance
        dwell = sum(max(inst.dwell_time(t.id, m) for m in inst.models.values()) for t in inst.targets)
        return scaling.up(3.0 * dwell + 3600.0 * (1 + len(inst.targets) / 10))

    def matrix(self, group: str) -> np.ndarray:
        """Transit (units) from node to node for the rigs of model group ``group``."""
        if group in self._matrix:
            return self._matrix[group]
        inst, arcs = self.instance, self.arcs
        rigs = arcs.groups[group]
        model = inst.model_of(rigs[0])
        big = self.capacity_u() + 1
        pos = {t.id: (t.x, t.y) for t in inst.targets}
        n = len(self.nodes)
        xy = np.array([pos[h] for h, _ in self.nodes] + [(0.0, 0.0)] * (self.size - n), dtype=float)
        for r in rigs:
            rg = inst.rig(r)
            xy[self.start_node[r]] = (rg.start.x, rg.start.y)
            xy[self.end_node[r]] = (rg.park.x, rg.park.y)
        speed = max(1e-3, min(model.max_speed, model.reverse_speed))
        dist = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        est = FAR_FACTOR * dist / speed + 2.0 * model.gear_change_s + FAR_EXTRA_S
        dwell = np.zeros(self.size)
        for k, (h, _) in enumerate(self.nodes):
            dwell[k] = inst.dwell_time(h, model)
        m = np.full((self.size, self.size), big, dtype=np.int64)
        holes = np.arange(n)
        m[np.ix_(holes, holes)] = np.ceil((est[:n, :n] + dwell[None, :n]) * scaling.UNITS_PER_S)
        for tid, ks in self.of_hole.items():  # never two heading nodes of one hole in a row
            m[np.ix_(ks, ks)] = big
        index = {nd: k for k, nd in enumerate(self.nodes)}
        if not self.heading_nodes:  # one node per hole: every heading maps to it
            index = {(h, b): k for k, (h, _) in enumerate(self.nodes) for b in arcs.headings[h]}

        def cost(o) -> float:
            return o.transition.duration_s + TOUCH_PENALTY_S * len(o.touches)

        for (i, j), opts in arcs.hole[group].items():
            a_nodes, b_nodes = self.of_hole.get(i, []), self.of_hole.get(j, [])
            if not a_nodes or not b_nodes:
                continue
            m[np.ix_(a_nodes, b_nodes)] = big
            if (group, i, j) in self.forbidden:
                continue
            over = self.cost_s.get((group, i, j))
            for o in opts:
                u, v = index.get((i, o.origin.heading)), index.get((j, o.dest.heading))
                if u is None or v is None:
                    continue
                c = scaling.up((over if over is not None else cost(o)) + dwell[v])
                m[u, v] = min(m[u, v], c)
        for (g, i, j) in self.forbidden:
            if g == group:
                m[np.ix_(self.of_hole.get(i, []), self.of_hole.get(j, []))] = big
        for r in rigs:
            s, e = self.start_node[r], self.end_node[r]
            m[s, :n] = np.ceil((est[s, :n] + dwell[None, :n]) * scaling.UNITS_PER_S)
            m[:n, e] = np.ceil((est[:n, e] + FAR_PARK_S) * scaling.UNITS_PER_S)
            for j, opts in arcs.start[r].items():
                ks = self.of_hole.get(j, [])
                m[s, ks] = big
                for o in opts:
                    v = index.get((j, o.dest.heading))
                    if v is not None:
                        m[s, v] = min(m[s, v], scaling.up(cost(o) + dwell[v]))
            for i, opts in arcs.park[r].items():
                ks = self.of_hole.get(i, [])
                m[ks, e] = big
                for o in opts:
                    u = index.get((i, o.origin.heading))
                    if u is not None:
                        m[u, e] = min(m[u, e], scaling.up(o.transition.duration_s + PARK_TOUCH_S * len(o.touches)))
            for (q, kind, h) in self.forbidden_legs:
                if q == r and kind == "start":
                    m[s, self.of_hole.get(h, [])] = big
                elif q == r and kind == "park":
                    m[self.of_hole.get(h, []), e] = big
            d = arcs.direct[r]
            rg = inst.rig(r)
            same = math.hypot(rg.start.x - rg.park.x, rg.start.y - rg.park.y) < 0.01
            m[s, e] = 0 if same else (d.duration_u if d is not None else big)
            m[e, :] = 0
        self._matrix[group] = m
        return m

    def known(self, group: str, i: str, j: str) -> bool:
        """Whether the tables hold hole pair (i, j) for ``group``."""
        return (i, j) in self.arcs.hole[group]

    # -- solving ------------------------------------------------------------------------------
    def solve(self, time_limit: float, initial: dict[str, list[str]] | None = None,
              seed: int = 0, first: str = "", drop: set[str] | frozenset[str] = frozenset()) -> Routes | None:
        """The best routing found within ``time_limit`` (s), from ``initial`` (rig -> holes in order)
        when given, less the holes of ``drop`` (a neighbourhood the search inserts again: every
        hole's disjunction then has a prohibitive penalty instead of being mandatory); None when
        the routing finds none. ``first``: a first-solution strategy of OR-Tools by name, or
        "strips" (:func:`.warmstart.strips`); default PATH_CHEAPEST_ARC."""
        inst, arcs = self.instance, self.arcs
        rigs = [r.id for r in inst.rigs]
        manager = pywrapcp.RoutingIndexManager(self.size, len(rigs), [self.start_node[r] for r in rigs],
                                               [self.end_node[r] for r in rigs])
        routing = pywrapcp.RoutingModel(manager)
        cb: dict[str, int] = {}
        for g in arcs.groups:
            cb[g] = routing.RegisterTransitMatrix(self.matrix(g).tolist())
        per_vehicle = [cb[arcs.group_of[r]] for r in rigs]
        for v, c in enumerate(per_vehicle):
            routing.SetArcCostEvaluatorOfVehicle(c, v)
        cap = self.capacity_u()
        routing.AddDimensionWithVehicleTransits(per_vehicle, 0, cap, True, "time")
        dim = routing.GetDimensionOrDie("time")
        dim.SetGlobalSpanCostCoefficient(SPAN_WEIGHT)
        target = scaling.up(self.balanced_s())
        for v in range(len(rigs)):
            dim.SetCumulVarSoftUpperBound(routing.End(v), target, BALANCE_WEIGHT)
        last = set(inst.rules.drill_last)
        ends = [manager.NodeToIndex(self.end_node[r]) for r in rigs]
        ends = [routing.End(v) for v in range(len(rigs))]
        last_idx = [manager.NodeToIndex(k) for h in last for k in self.of_hole.get(h, [])]
        for tid, ks in self.of_hole.items():
            idx = [manager.NodeToIndex(k) for k in ks]
            if drop:
                routing.AddDisjunction(idx, DROP_PENALTY)
            else:
                routing.AddDisjunction(idx)
            banned = [v for v, r in enumerate(rigs) if not inst.may_drill(r, tid) or (r, tid) in self.banned]
            for i in idx:
                if banned:
                    routing.VehicleVar(i).RemoveValues(banned)
                if tid in last:
                    routing.NextVar(i).SetValues(ends + [x for x in last_idx if x != i])
        for a, x in self.before:
            for ka in self.of_hole.get(a, []):
                for kx in self.of_hole.get(x, []):
                    routing.solver().Add(dim.CumulVar(manager.NodeToIndex(ka)) <= dim.CumulVar(manager.NodeToIndex(kx)))
        params = pywrapcp.DefaultRoutingSearchParameters()
        params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
        params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
        params.time_limit.FromMilliseconds(int(max(0.2, time_limit) * 1000))
        params.log_search = False
        t0 = time.monotonic()
        sol = None
        initial = repaired(self.instance, initial, self._may) if initial else (
            strips(self.instance, self._may) if first == "strips" else None)
        if first and first != "strips":
            params.first_solution_strategy = getattr(routing_enums_pb2.FirstSolutionStrategy, first)
        if initial:
            routes = []
            for r in rigs:
                seq = [h for h in initial.get(r, []) if h not in drop]
                ks = self._choose_nodes(arcs.group_of[r], r, seq) if self.heading_nodes else \
                    [self.of_hole[h][0] for h in seq]
                routes.append(ks)
            def read(node_routes: list[list[int]]):
                return routing.ReadAssignmentFromRoutes([[manager.NodeToIndex(k) for k in ks] for ks in node_routes],
                                                        True)
            init = None
            if drop:  # put the neighbourhood back first: the local search of a large bench may not get to it
                init = read(self._reinserted(rigs, routes, [h for h in self.of_hole if h in drop]))
            if init is None:
                init = read(routes)
            if init is not None:
                sol = routing.SolveFromAssignmentWithParameters(init, params)
        if sol is None:
            params.time_limit.FromMilliseconds(int(max(0.2, time_limit - (time.monotonic() - t0)) * 1000))
            sol = routing.SolveWithParameters(params)
        if sol is None:
            return None
        visits: dict[str, list[tuple[str, int]]] = {}
        far: set[tuple[str, str, str]] = set()
        span = 0
        for v, r in enumerate(rigs):
            idx = routing.Start(v)
            seq: list[tuple[str, int]] = []
            while not routing.IsEnd(idx):
                idx = sol.Value(routing.NextVar(idx))
                node = manager.IndexToNode(idx)
                if node < len(self.nodes):
                    seq.append(self.nodes[node])
            g = arcs.group_of[r]
            if not self.heading_nodes:
                seq = list(zip([h for h, _ in seq], self.headings_along(r, [h for h, _ in seq])))
            for (a, _), (b, _) in zip(seq, seq[1:]):
                if not self.known(g, a, b):
                    far.add((g, a, b))
            visits[r] = seq
            span = max(span, sol.Value(dim.CumulVar(routing.End(v))))
        if span > cap or sum(len(v) for v in visits.values()) < len(self.of_hole):
            return None
        return Routes(visits, scaling.seconds(span), far)

    def balanced_s(self) -> float:
        """The makespan (s) if the rigs shared the dwell evenly and drove the median neighbour arc
        into every hole: the target of each rig's end time."""
        inst, arcs = self.instance, self.arcs
        model = inst.model_of(inst.rigs[0].id)
        durs = [o.transition.duration_s for g in arcs.hole.values() for opts in g.values() for o in opts]
        move = float(np.median(durs)) if durs else 0.0
        work = sum(inst.dwell_time(t.id, model) + move for t in inst.targets)
        return work / len(inst.rigs)

    def _reinserted(self, rigs: list[str], routes: list[list[int]], holes: list[str]) -> list[list[int]]:
        """``routes`` (the node lists of ``rigs``, in order) with the holes of ``holes`` inserted one by one
        where the routing's objective (``SPAN_WEIGHT`` x the makespan + the total transit, on the
        matrices) grows least: over the rigs that may drill the hole, its nodes and every place in the
        route that keeps the drill-last rule (a drill-last node followed only by another or the end).
        A hole that fits nowhere is left out (the local search may still insert it)."""
        last = set(self.instance.rules.drill_last)
        last_nodes = np.array(sorted(k for h in last for k in self.of_hole.get(h, [])), dtype=np.int64)
        paths = [np.array([self.start_node[r], *ks, self.end_node[r]], dtype=np.int64) for r, ks in zip(rigs, routes)]
        mats = [self.matrix(self.arcs.group_of[r]) for r in rigs]
        ends = np.array([float(m[p[:-1], p[1:]].sum()) for p, m in zip(paths, mats)])
        for h in holes:
            nodes = np.array(self.of_hole[h], dtype=np.int64)
            best = None
            for v, r in enumerate(rigs):
                if not self._may(r, h):
                    continue
                p, m = paths[v], mats[v]
                a, b = p[:-1], p[1:]
                delta = m[np.ix_(a, nodes)] + m[np.ix_(nodes, b)].T - m[a, b][:, None]  # (place, node)
                fits = (b == p[-1]) | np.isin(b, last_nodes) if h in last else ~np.isin(a, last_nodes)
                if not fits.any():
                    continue
                others = float(np.delete(ends, v).max()) if len(ends) > 1 else 0.0
                score = SPAN_WEIGHT * np.maximum(others, ends[v] + delta) + delta
                score[~fits] = np.inf
                i, k = np.unravel_index(int(np.argmin(score)), score.shape)
                if best is None or score[i, k] < best[0]:
                    best = (float(score[i, k]), v, int(i), int(nodes[k]), float(delta[i, k]))
            if best is not None:
                _, v, i, k, d = best
                paths[v] = np.insert(paths[v], i + 1, k)
                ends[v] += d
        return [p[1:-1].tolist() for p in paths]

    def _may(self, rig: str, hole: str) -> bool:
        return self.instance.may_drill(rig, hole) and (rig, hole) not in self.banned

    def _pair_costs(self, group: str) -> dict[tuple[str, str], dict[tuple[int, int], float]]:
        """Hole pair -> (origin heading, destination heading) -> the routing's cost (s) of the
        fastest table motion (``TOUCH_PENALTY_S`` per touched pile; overrides of :meth:`set_cost`)."""
        cache = self.__dict__.setdefault("_pairs", {})
        if group not in cache:
            out: dict[tuple[str, str], dict[tuple[int, int], float]] = {}
            for (i, j), opts in self.arcs.hole[group].items():
                d = out.setdefault((i, j), {})
                for o in opts:
                    c = o.transition.duration_s + TOUCH_PENALTY_S * len(o.touches)
                    k = (o.origin.heading, o.dest.heading)
                    d[k] = min(d.get(k, math.inf), c)
            cache[group] = out
        return cache[group]

    def headings_along(self, rig: str, seq: list[str]) -> list[int]:
        """The grid heading of each hole of ``seq`` along the cheapest path of heading pairs
        (dynamic programming over the tables' motions; estimates where the tables hold none)."""
        if not seq:
            return []
        inst, arcs = self.instance, self.arcs
        g = arcs.group_of[rig]
        pairs = self._pair_costs(g)
        model = inst.model_of(rig)
        speed = max(1e-3, min(model.max_speed, model.reverse_speed))
        pos = {t.id: (t.x, t.y) for t in inst.targets}
        rg = inst.rig(rig)

        def est(p, q) -> float:
            return FAR_FACTOR * math.dist(p, q) / speed + 2.0 * model.gear_change_s + FAR_EXTRA_S

        def leg(opts, key, per_touch: float = TOUCH_PENALTY_S) -> dict[int, float]:
            out: dict[int, float] = {}
            for o in opts:
                b = key(o)
                out[b] = min(out.get(b, math.inf), o.transition.duration_s + per_touch * len(o.touches))
            return out
        first = arcs.start[rig].get(seq[0])
        into = leg(first, lambda o: o.dest.heading) if first is not None else {}
        best = {b: into.get(b, math.inf if first is not None else est((rg.start.x, rg.start.y), pos[seq[0]]))
                for b in arcs.headings[seq[0]]}
        back: list[dict[int, int]] = []
        for i, j in zip(seq, seq[1:]):
            table = pairs.get((i, j))
            far = est(pos[i], pos[j])
            nb, bk = {}, {}
            for b in arcs.headings[j]:
                cands = [(best[a] + (table.get((a, b), math.inf) if table is not None else far), a) for a in best]
                nb[b], bk[b] = min(cands)
            best = nb
            back.append(bk)
        out_opts = arcs.park[rig].get(seq[-1])
        park = leg(out_opts, lambda o: o.origin.heading, PARK_TOUCH_S) if out_opts is not None else {}
        far_park = est(pos[seq[-1]], (rg.park.x, rg.park.y)) + FAR_PARK_S
        b = min(best, key=lambda a: best[a] + park.get(a, math.inf if out_opts is not None else far_park))
        out = [b]
        for bk in reversed(back):
            b = bk[b]
            out.append(b)
        return out[::-1]

    def _choose_nodes(self, group: str, rig: str, seq: list[str]) -> list[int]:
        """The heading nodes of ``seq`` along the cheapest path through its headings (dynamic
        programming over the matrix; the start and end nodes are the route's ends)."""
        if not seq:
            return []
        m = self.matrix(group)
        layers = [self.of_hole[h] for h in seq]
        best = {k: int(m[self.start_node[rig], k]) for k in layers[0]}
        back: list[dict[int, int]] = []
        for prev_layer, layer in zip(layers, layers[1:]):
            nb, bk = {}, {}
            for k in layer:
                u = min(prev_layer, key=lambda p: best[p] + int(m[p, k]))
                nb[k], bk[k] = best[u] + int(m[u, k]), u
            best = nb
            back.append(bk)
        k = min(layers[-1], key=lambda q: best[q] + int(m[q, self.end_node[rig]]))
        out = [k]
        for bk in reversed(back):
            k = bk[k]
            out.append(k)
        return out[::-1]
