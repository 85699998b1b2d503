"""From a plan to a simple temporal network (the paper's sections 3.4 and 3.5).

Each rig's timeline is cut into *intervals*, each with the convex polygon the
rig occupies during it:

* ``start``: standing on the start pose, from time zero until the rig leaves;
* ``move``: one piece of a move (the path cut by :func:`dp3_cp.motion.sweep.piece_bounds`
  into pieces of like curvature and gear; polygon: the hull of the piece's
  footprints, :func:`dp3_cp.motion.sweep.hulls`);
* ``level``, ``drill``, ``delevel``: standing on a hole (polygon: its footprint);
* ``park``: standing on the park pose, from the arrival on (open-ended).

The intervals of a rig follow each other: interval ``k`` runs from time point
``points[k]`` to ``points[k + 1]``, so a wait is part of the interval before
the point where the rig holds (the rig stays in that interval's polygon), and
point ``k`` happens when the rig *departs* into interval ``k``. Minimum
durations: a move piece takes its planned driving time (the plan's own
moving stretches, and ``gear_change_s`` at each cusp; stand-stills in the plan
that are not gear changes are waits and are dropped), an activity its
nominal duration (``level_s``, the hole's drilling time, ``delevel_s``).

Between rigs, the coordination precedences the plan relies on:

* two intervals of different rigs whose polygons meet: the earlier one (in
  the plan's times) ends before the later one starts;
* an interval of another rig whose polygon comes within ``pile_radius`` of hole
  ``k`` before the plan drills ``k``: it ends before ``k``'s drilling ends (when
  the pile appears);
* ``rules.drill_last``: every other hole's drilling starts no later than the
  drilling start of a ``drill_last`` hole.

Redundant precedences are dropped: ``a_i -> b_j`` (point ``i`` of rig ``a``
before point ``j`` of rig ``b``) is implied by the chains when some
``a_i' -> b_j'`` with ``i' >= i`` and ``j' <= j`` is kept. Spatial pairs come
from a shapely STRtree query.

The earliest-time solution of the network is the fastest execution of the plan
with its order kept: for a plan without waits it reproduces the plan's times,
and a wait the plan does not need shows up as slack.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from ..geometry import footprint
from ..instance import Instance, Pose, RigModel
from ..motion.sweep import HULL_INFLATE, hulls, piece_bounds
from ..plan import H, T, X, Y, Activity, Move, Plan, RigPlan
from ..stn import INF, ORIGIN, STN

TIME_TOL = 1e-6  #: s; two plan times closer than this count as equal
STILL_M = 1e-9  #: m; a stretch shorter than this is a stand-still


@dataclass(frozen=True, eq=False)
class Interval:
    """A stretch of one rig's timeline spent inside one convex ``polygon``.

    ``kind``: start, move, level, drill, delevel or park. ``leg``: index of the leg in
    the rig's plan (-1 for start and park). ``rows``: for a move piece, the first and
    last sample of the piece in the move's nominal path (:attr:`RigTimeline.nominal`).
    ``min_s``: minimum duration (s). ``plan_start``/``plan_end``: the plan's times (s;
    ``plan_end`` is inf for park).
    """

    rig: str
    index: int
    kind: str
    leg: int
    target: str | None
    rows: tuple[int, int]
    min_s: float
    plan_start: float
    plan_end: float
    polygon: Polygon


@dataclass
class RigTimeline:
    """The chain of one rig: ``intervals[k]`` runs from ``points[k]`` to ``points[k + 1]`` (STN ids).

    ``points[0]`` is the STN origin; the last interval (park) has no end point.
    ``nominal[leg]``: the wait-free path of each move leg (N, 5), times from the
    move's departure (s), cusps held ``gear_change_s``.
    """

    rig: str
    model: RigModel
    intervals: list[Interval]
    points: list[int]
    chain: list[int]  #: STN constraint id of points[k] -> points[k + 1] (min duration of interval k)
    nominal: dict[int, np.ndarray] = field(default_factory=dict)

    @property
    def final_point(self) -> int:
        """The park arrival (the start of the last interval)."""
        return self.points[-1]


@dataclass
class PlanSTN:
    """The STN of a plan, its rigs' timelines, and the TTC point (after every park arrival)."""

    stn: STN
    rigs: dict[str, RigTimeline]
    ttc_point: int
    ttc_links: dict[str, int]  #: rig -> constraint id final_point -> ttc_point
    precedences: list[tuple[str, int, str, int, str]]  #: (rig a, point idx, rig b, point idx, label) kept
    stats: dict[str, int]

    def plan_times(self, rig: str) -> np.ndarray:
        """The plan's time (s) of each point of a rig's chain."""
        return np.array([iv.plan_start for iv in self.rigs[rig].intervals])

    def earliest_times(self, rig: str) -> np.ndarray:
        """Earliest consistent times (s) of each point of a rig's chain."""
        return np.array([self.stn.earliest(p) for p in self.rigs[rig].points])

    def ttc(self) -> float:
        """Earliest time (s) of the last park arrival: the TTC estimate."""
        return self.stn.earliest(self.ttc_point)


# ---------------------------------------------------------------------------------------
# Wait-free paths
# ---------------------------------------------------------------------------------------

def nominal_path(path: np.ndarray, model: RigModel) -> tuple[np.ndarray, np.ndarray]:
    """The path without its waits: times from departure (s), each cusp held ``gear_change_s``.

    Returns ``(nominal, src)``: the (M, 5) path and, per nominal sample, the index in
    ``path`` of the sample it stands for (the *last* sample of a stand-still run, i.e.
    the departure). Driving stretches keep their planned durations.
    """
    path = np.asarray(path, float)
    n = len(path)
    ds = np.hypot(np.diff(path[:, 1]), np.diff(path[:, 2])) if n > 1 else np.zeros(0)
    rows: list[np.ndarray] = []
    src: list[int] = []
    t = 0.0
    i = 0
    prev_gear: float | None = None
    while i < n:
        j = i
        while j + 1 < n and ds[j] <= STILL_M:
            j += 1  # samples i..j stand at one pose; j is the departure sample
        out_gear = path[j, 4]
        if i > 0:
            t += path[i, 0] - path[i - 1, 0]  # driving stretch into this pose keeps its time
        if prev_gear is not None and j + 1 < n and out_gear != prev_gear:
            arrive = path[i].copy()
            arrive[0] = t
            arrive[4] = out_gear
            rows.append(arrive)
            src.append(i)
            t += model.gear_change_s
        row = path[j].copy()
        row[0] = t
        rows.append(row)
        src.append(j)
        if j + 1 < n:
            prev_gear = out_gear
        i = j + 1
    return np.array(rows), np.array(src, dtype=int)


# ---------------------------------------------------------------------------------------
# Building
# ---------------------------------------------------------------------------------------

def _stand_polygon(pose: Pose, model: RigModel) -> Polygon:
    return footprint(pose, model, inflate=HULL_INFLATE)


def _timeline_intervals(instance: Instance, rp: RigPlan) -> tuple[list[Interval], dict[int, np.ndarray]]:
    rig = instance.rig(rp.id)
    model = instance.model_of(rp.id)
    out: list[Interval] = []
    nominal: dict[int, np.ndarray] = {}

    rows_: list[list] = []  # kind, leg, target, rows, min_s, plan_start, polygon

    def add(kind: str, leg: int, target: str | None, rows: tuple[int, int], min_s: float,
            t0: float, poly: Polygon) -> None:
        rows_.append([kind, leg, target, rows, float(min_s), float(t0), poly])

    if rp.legs:
        add("start", -1, None, (0, 0), 0.0, 0.0, _stand_polygon(rig.start, model))
    pose = rig.start
    for li, leg in enumerate(rp.legs):
        if isinstance(leg, Move):
            nom, src = nominal_path(leg.path, model)
            nominal[li] = nom
            bounds = piece_bounds(nom)
            polys = hulls(nom, bounds, model)
            for (a, b), poly in zip(bounds, polys):
                # a piece starts when the rig departs along it (after any wait in the plan)
                add("move", li, leg.dest, (int(a), int(b)), nom[b, 0] - nom[a, 0], leg.path[src[a], T], poly)
            last = leg.path[-1]
            pose = Pose(float(last[X]), float(last[Y]), float(last[H]))
        else:
            assert isinstance(leg, Activity)
            target = instance.target(leg.target)
            if leg.kind == "level":
                nom_s = model.level_s
            elif leg.kind == "drill":
                nom_s = instance.drill_time(leg.target, model)
            else:
                nom_s = model.delevel_s
            stand = Pose(target.x, target.y, pose.heading)
            add(leg.kind, li, leg.target, (0, 0), nom_s, leg.t_start, _stand_polygon(stand, model))
    if rp.removed_at_s is None:
        park_t = rp.legs[-1].t_end if rp.legs else 0.0
        add("park", -1, None, (0, 0), 0.0, park_t, _stand_polygon(rig.park, model))
    for k, (kind, leg, target, rows, min_s, t0, poly) in enumerate(rows_):
        if k + 1 < len(rows_):
            t1 = rows_[k + 1][5]
        elif kind == "park":
            t1 = INF
        else:  # a removed rig: gone after its last leg
            t1 = float(rp.removed_at_s if rp.removed_at_s is not None else rp.legs[-1].t_end)
        out.append(Interval(rp.id, k, kind, leg, target, rows, min_s, t0, t1, poly))
    return out, nominal


def _pareto(pairs: list[tuple[int, int, str]]) -> list[tuple[int, int, str]]:
    """Keep the precedences ``i -> j`` not implied by another ``i' -> j'`` with i' >= i, j' <= j."""
    best_j = math.inf
    kept = []
    for i, j, label in sorted(pairs, key=lambda p: (-p[0], p[1])):
        if j < best_j:
            kept.append((i, j, label))
            best_j = j
    return kept


def build_plan_stn(instance: Instance, plan: Plan, skip: frozenset[str] | set[str] = frozenset()) -> PlanSTN:
    """The STN of ``plan``: per-rig chains with minimum durations, coordination and pile precedences.

    Rigs in ``skip`` (taken off the bench) get no timeline.
    """
    stn = STN()
    rigs: dict[str, RigTimeline] = {}
    for rp in plan.rigs:
        if rp.id in skip:
            continue
        intervals, nominal = _timeline_intervals(instance, rp)
        points = [ORIGIN]
        chain: list[int] = []
        for iv in intervals:
            if iv.kind == "park":
                break
            p = stn.add_point(f"{rp.id}/{iv.index + 1}")
            chain.append(stn.add_constraint(points[-1], p, lb=iv.min_s, ub=INF,
                                            label=f"{rp.id} {iv.kind} #{iv.index} >= {iv.min_s:g} s"))
            points.append(p)
        rigs[rp.id] = RigTimeline(rp.id, instance.model_of(rp.id), intervals, points, chain, nominal)

    # coordination: spatially overlapping intervals of different rigs, in the plan's order
    all_iv = [iv for tl in rigs.values() for iv in tl.intervals]
    polys = np.array([iv.polygon for iv in all_iv], dtype=object)
    tree = shapely.STRtree(polys)
    left, right = tree.query(polys, predicate="intersects")
    pairs: dict[tuple[str, str], list[tuple[int, int, str]]] = {}
    ambiguous = 0
    for a, b in zip(left.tolist(), right.tolist()):
        if a >= b:
            continue
        I, J = all_iv[a], all_iv[b]
        if I.rig == J.rig:
            continue
        if I.plan_end <= J.plan_start + TIME_TOL:
            first, second = I, J
        elif J.plan_end <= I.plan_start + TIME_TOL:
            first, second = J, I
        else:  # the polygons meet but the plan runs both at once: order by start (conservative)
            ambiguous += 1
            first, second = (I, J) if (I.plan_start, I.rig) <= (J.plan_start, J.rig) else (J, I)
        if first.kind == "park":  # a parked rig never leaves
            continue
        pairs.setdefault((first.rig, second.rig), []).append(
            (first.index + 1, second.index, f"{first.rig} {first.kind} #{first.index} before "
                                            f"{second.rig} {second.kind} #{second.index}"))

    # piles: an interval of another rig near hole k, before k's pile appears, ends before the drill ends
    drills = [(iv, instance.target(iv.target)) for iv in all_iv if iv.kind == "drill"]
    n_pile = 0
    if drills:
        for iv_d, tgt in drills:
            radius = rigs[iv_d.rig].model.pile_radius
            near = tree.query(Point(tgt.x, tgt.y).buffer(max(radius, 1e-6)), predicate="intersects")
            for idx in near.tolist():
                iv = all_iv[idx]
                if iv.rig == iv_d.rig or iv.kind == "park":
                    continue
                if iv.polygon.distance(Point(tgt.x, tgt.y)) >= radius:
                    continue
                if iv.plan_end <= iv_d.plan_end + TIME_TOL:
                    n_pile += 1
                    pairs.setdefault((iv.rig, iv_d.rig), []).append(
                        (iv.index + 1, iv_d.index + 1, f"{iv.rig} {iv.kind} #{iv.index} before pile {tgt.id}"))

    # drill_last: other holes' drilling starts before a drill_last hole's drilling starts
    last = set(instance.rules.drill_last)
    if last:
        for iv_l in (iv for iv, _ in drills if iv.target in last):
            for iv_o in (iv for iv, _ in drills if iv.target not in last):
                if iv_o.rig != iv_l.rig:
                    pairs.setdefault((iv_o.rig, iv_l.rig), []).append(
                        (iv_o.index, iv_l.index, f"drill {iv_o.target} starts before drill_last {iv_l.target}"))

    kept: list[tuple[str, int, str, int, str]] = []
    n_raw = 0
    for (ra, rb), lst in pairs.items():
        n_raw += len(lst)
        for i, j, label in _pareto(lst):
            kept.append((ra, i, rb, j, label))
            stn.add_constraint(rigs[ra].points[i], rigs[rb].points[j], lb=0.0, ub=INF, label=label)

    ttc = stn.add_point("ttc")
    links = {r: stn.add_constraint(tl.final_point, ttc, lb=0.0, ub=INF, label=f"ttc after {r}")
             for r, tl in rigs.items()}
    stats = {"points": stn.n_points, "constraints": stn.n_constraints, "intervals": len(all_iv),
             "precedences_raw": n_raw, "precedences": len(kept), "pile_precedences": n_pile,
             "ambiguous_pairs": ambiguous}
    return PlanSTN(stn, rigs, ttc, links, kept, stats)
