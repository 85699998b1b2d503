"""A true lower bound on the TTC of every plan of a bench (whatever solver made it).

Relaxation (the *assignment relaxation*): drop motion geometry, piles,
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
    m.minimize(T)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = max(0.1, time_limit)
    solver.parameters.num_workers = max(1, workers)
    solver.parameters.random_seed = seed
    status = solver.solve(m)
    if status == cp_model.INFEASIBLE:
        return Bound(0.0, RELAXATION, infeasible=True)
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return Bound(scaling.seconds(math.floor(solver.best_objective_bound)), RELAXATION)
    return Bound(scaling.seconds(max(0, math.floor(solver.best_objective_bound))), RELAXATION)
