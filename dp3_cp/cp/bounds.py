"""A true lower bound on the TTC of every plan of a bench (whatever solver made it): the larger of
two relaxations, each solved by CP-SAT, whose proven objective bound is reported.

The *routing relaxation* (:func:`routing_bound`, a multi-depot makespan routing
relaxation): every hole has exactly one predecessor (another hole of the same
rig, the rig's start pose, or "far") and one successor (a hole of the same rig,
the rig's park pose, or "far"); a rig's park arrival is at least its dwell plus
the straight-line time at top speed of every motion into its holes and of its
park leg. Arcs are kept between each hole and its ``K_NEAREST`` nearest holes
(both ways); a predecessor beyond them is at least as far as the K-th nearest
hole, which is what "far" costs, so the relaxation stays valid; subtours are
allowed (the relaxation of the circuit is the assignment problem's).

The *assignment relaxation*: drop motion geometry, piles,
coordination and order; keep that every hole is drilled by one rig allowed to
drill it, at nominal level + drill + de-level time, and that every motion of a
rig lasts at least the straight-line distance between the bit positions it
joins divided by the rig's top speed (forward or reverse, whichever is larger).
A rig's park arrival is then at least its *load*: the sum over its holes of the
dwell plus the least motion into the hole (from the nearest other hole or the
rig's start), plus the least motion from one of its holes to its park pose (or
its start-to-park distance when it drills nothing). Also, for every hole the
rig drilling it needs start -> hole -> park at least. TTC >= min over
assignments of the largest load. CP-SAT solves this small assignment problem;
the reported bound is its proven objective bound (so it stays a bound even when
the time limit stops the search), with every figure rounded **down** to model
units first.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ortools.sat.python import cp_model

from ..instance import Instance
from . import scaling

RELAXATION = ("assignment relaxation: nominal dwell per hole + straight-line distance / top speed for each "
              "motion into a hole and to park, balanced over the rigs (no geometry, piles or coordination)")


@dataclass(frozen=True)
class Bound:
    """A lower bound on TTC (s), what it relaxes, and whether the relaxation itself is infeasible."""

    ttc_s: float
    relaxation: str
    infeasible: bool = False


def _speed(instance: Instance, rig_id: str) -> float:
    m = instance.model_of(rig_id)
    return max(m.max_speed, m.reverse_speed)


def lower_bound(instance: Instance, *, time_limit: float = 2.0, workers: int = 1, seed: int = 0) -> Bound:
    """The larger of the assignment- and routing-relaxation bounds of ``instance`` (see module
    docstring), each given half of ``time_limit`` (s)."""
    first = assignment_bound(instance, time_limit=0.5 * time_limit, workers=workers, seed=seed)
    if first.infeasible:
        return first
    second = routing_bound(instance, time_limit=0.5 * time_limit, workers=workers, seed=seed)
    return second if second.ttc_s > first.ttc_s or second.infeasible else first


def assignment_bound(instance: Instance, *, time_limit: float = 2.0, workers: int = 1, seed: int = 0) -> Bound:
    """The assignment-relaxation bound of ``instance`` (see module docstring)."""
    xy = np.array([[t.x, t.y] for t in instance.targets], dtype=float)
    ids = [t.id for t in instance.targets]
    n = len(ids)
    dmat = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    np.fill_diagonal(dmat, np.inf)
    nearest = dmat.min(axis=0) if n > 1 else np.full(n, np.inf)
    m = cp_model.CpModel()
    T = m.new_int_var(0, 10 ** 12, "ttc")
    a: dict[tuple[str, int], cp_model.IntVar] = {}
    for rig in instance.rigs:
        r = rig.id
        v = _speed(instance, r)
        model = instance.model_of(r)
        d_start = np.hypot(xy[:, 0] - rig.start.x, xy[:, 1] - rig.start.y)
        d_park = np.hypot(xy[:, 0] - rig.park.x, xy[:, 1] - rig.park.y)
        used = m.new_bool_var(f"used_{r}")
        terms = []
        park_terms = []
        for k, tid in enumerate(ids):
            if not instance.may_drill(r, tid) or not instance.allowed_headings_deg(tid):
                continue
            lit = m.new_bool_var(f"a_{r}_{tid}")
            a[(r, k)] = lit
            m.add_implication(lit, used)
            dwell = model.level_s + instance.drill_time(tid, model) + model.delevel_s
            into = min(nearest[k], d_start[k]) / v
            terms.append((scaling.down(dwell + into), lit))
            m.add(T >= scaling.down(d_start[k] / v + dwell + d_park[k] / v)).only_enforce_if(lit)
            park_terms.append(scaling.down(d_park[k] / v))
        least_park = min(park_terms) if park_terms else 0
        direct = scaling.down(math.hypot(rig.start.x - rig.park.x, rig.start.y - rig.park.y) / v)
        m.add(T >= sum(c * l for c, l in terms) + least_park * used + direct * (1 - used))
        if not terms:
            m.add(used == 0)
    for k, tid in enumerate(ids):
        lits = [a[(r.id, k)] for r in instance.rigs if (r.id, k) in a]
        if not lits:
            return Bound(0.0, RELAXATION, infeasible=True)
        m.add_exactly_one(lits)
    return _proven(m, T, RELAXATION, time_limit, workers, seed)


K_NEAREST = 6  #: the routing relaxation's hole-to-hole arcs: each hole's nearest holes, both ways
ROUTING_RELAXATION = ("routing relaxation: every hole one predecessor and one successor of the same rig "
                      "(its nearest holes, its start or park, or farther), nominal dwell + straight line at "
                      "top speed, makespan over the rigs (no geometry, piles or coordination)")


def routing_bound(instance: Instance, *, time_limit: float = 2.0, workers: int = 1, seed: int = 0) -> Bound:
    """The routing-relaxation bound of ``instance`` (see module docstring)."""
    ids = [t.id for t in instance.targets]
    n = len(ids)
    rigs = [r.id for r in instance.rigs]
    if n == 0:
        return Bound(0.0, ROUTING_RELAXATION)
    xy = np.array([[t.x, t.y] for t in instance.targets], dtype=float)
    dmat = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    np.fill_diagonal(dmat, np.inf)
    k = min(K_NEAREST, n - 1)
    near = np.argsort(dmat, axis=1)[:, :k] if k else np.zeros((n, 0), dtype=int)
    far_in = np.sort(dmat, axis=0)[k - 1] if k else np.full(n, np.inf)  # the k-th nearest predecessor
    arcs = sorted({(int(i), int(j)) for i in range(n) for j in near[i]} | {(int(j), int(i)) for i in range(n)
                                                                             for j in near[i]})
    m = cp_model.CpModel()
    T = m.new_int_var(0, 10 ** 12, "ttc")
    a = {}
    for r in rigs:
        for j, tid in enumerate(ids):
            if instance.may_drill(r, tid) and instance.allowed_headings_deg(tid):
                a[(r, j)] = m.new_bool_var(f"a_{r}_{j}")
    for j in range(n):
        lits = [a[(r, j)] for r in rigs if (r, j) in a]
        if not lits:
            return Bound(0.0, ROUTING_RELAXATION, infeasible=True)
        m.add_exactly_one(lits)
    x = {(i, j): m.new_bool_var(f"x_{i}_{j}") for i, j in arcs}
    fin = [m.new_bool_var(f"fin_{j}") if np.isfinite(far_in[j]) else None for j in range(n)]
    fout = [m.new_bool_var(f"fout_{i}") if n > 1 else None for i in range(n)]
    into: dict[int, list] = {j: [] for j in range(n)}
    out: dict[int, list] = {i: [] for i in range(n)}
    for (i, j), v in x.items():
        into[j].append(v)
        out[i].append(v)
    load: dict[str, list] = {r: [] for r in rigs}
    driven: dict[tuple[int, int], list] = {arc: [] for arc in x}
    for r in rigs:
        rg = instance.rig(r)
        model = instance.model_of(r)
        v = _speed(instance, r)
        d_start = np.hypot(xy[:, 0] - rg.start.x, xy[:, 1] - rg.start.y)
        d_park = np.hypot(xy[:, 0] - rg.park.x, xy[:, 1] - rg.park.y)
        direct = m.new_bool_var(f"direct_{r}")
        starts, parks = [direct], [direct]
        for j in range(n):
            if (r, j) not in a:
                continue
            s_ = m.new_bool_var(f"s_{r}_{j}")
            p_ = m.new_bool_var(f"p_{r}_{j}")
            m.add_implication(s_, a[(r, j)])
            m.add_implication(p_, a[(r, j)])
            into[j].append(s_)
            out[j].append(p_)
            starts.append(s_)
            parks.append(p_)
            dwell = instance.dwell_time(ids[j], model)
            load[r] += [(scaling.down(dwell), a[(r, j)]), (scaling.down(d_start[j] / v), s_),
                        (scaling.down(d_park[j] / v), p_)]
            if fin[j] is not None:
                z = m.new_bool_var(f"zf_{r}_{j}")
                m.add_bool_and([fin[j], a[(r, j)]]).only_enforce_if(z)
                m.add_bool_or([fin[j].Not(), a[(r, j)].Not(), z])
                load[r].append((scaling.down(far_in[j] / v), z))
        m.add_exactly_one(starts)
        m.add_exactly_one(parks)
        dd = math.hypot(rg.start.x - rg.park.x, rg.start.y - rg.park.y) / v
        load[r].append((scaling.down(dd), direct))
        for (i, j), xv in x.items():
            if (r, i) in a and (r, j) in a:
                z = m.new_bool_var(f"z_{r}_{i}_{j}")
                m.add_implication(z, xv)
                m.add_implication(z, a[(r, j)])
                m.add_implication(z, a[(r, i)])
                load[r].append((scaling.down(dmat[i, j] / v), z))
                driven[(i, j)].append(z)
    for arc, xv in x.items():  # an arc is driven by the rig that drills both its holes
        m.add(sum(driven[arc]) == xv)
    for j in range(n):
        m.add_exactly_one(into[j] + ([fin[j]] if fin[j] is not None else []))
        m.add_exactly_one(out[j] + ([fout[j]] if fout[j] is not None else []))
    if n > 1:
        m.add(sum(f for f in fin if f is not None) == sum(f for f in fout if f is not None))
    for r in rigs:
        m.add(T >= sum(c * lit for c, lit in load[r]))
    return _proven(m, T, ROUTING_RELAXATION, time_limit, workers, seed)


def _proven(m: cp_model.CpModel, T, relaxation: str, time_limit: float, workers: int, seed: int) -> Bound:
    """Minimise ``T`` in ``m`` within ``time_limit`` (s): CP-SAT's proven objective bound, rounded down."""
    m.minimize(T)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = max(0.1, time_limit)
    solver.parameters.num_workers = max(1, workers)
    solver.parameters.random_seed = seed
    status = solver.solve(m)
    if status == cp_model.INFEASIBLE:
        return Bound(0.0, relaxation, infeasible=True)
    return Bound(scaling.seconds(max(0, math.floor(solver.best_objective_bound))), relaxation)
