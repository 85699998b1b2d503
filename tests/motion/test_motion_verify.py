"""A plan built from oracle transitions on a tiny bench passes ``dp3_cp.verify``."""
from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from dp3_cp.instance import load_instance
from dp3_cp.motion.api import Endpoint
from dp3_cp.motion.oracle import Oracle
from dp3_cp.plan import Activity, Move, Plan, RigPlan
from dp3_cp.verify import verify

ROOT = Path(__file__).resolve().parents[2]


def _legs(oracle, instance, rig_id, route):
    """Legs of one rig driving ``route`` (endpoints) with nominal activities, back to back."""
    model = instance.model_of(rig_id)
    legs, t = [], 0.0
    name = {"start": "start", "park": "park"}
    drilled: set[str] = set()
    for a, b in zip(route, route[1:]):
        tr = oracle.transition(rig_id, a, b, frozenset(drilled))  # around the piles already there
        assert tr is not None and not (tr.touches & drilled)
        if a.is_hole:
            drilled.add(a.ref)
        path = tr.path.copy()
        path[:, 0] += t
        legs.append(Move(name.get(a.kind, a.ref), name.get(b.kind, b.ref), path))
        t = float(path[-1, 0])
        if b.is_hole:
            for kind, dur in (("level", model.level_s), ("drill", instance.drill_time(b.ref, model)),
                              ("delevel", model.delevel_s)):
                legs.append(Activity(kind, b.ref, t, t + dur))
                t += dur
    return legs, t


def _best_route(oracle, rig_id, holes):
    best = None
    for hs in itertools.product(range(0, 8, 2), repeat=len(holes)):
        route = [Endpoint.start(rig_id)] + [Endpoint.hole(h, k) for h, k in zip(holes, hs)] + [Endpoint.park(rig_id)]
        trs = [oracle.transition(rig_id, a, b, frozenset(h for h in holes[:max(i - 1, 0)] if h != a.ref))
               for i, (a, b) in enumerate(zip(route, route[1:]))]
        if all(trs):
            d = sum(t.duration_s for t in trs)
            if best is None or d < best[0]:
                best = (d, route)
    assert best is not None
    return best[1]


@pytest.fixture(scope="module")
def planned():
    instance = load_instance(ROOT / "instances" / "tiny2_row.json")
    oracle = Oracle(instance)
    return instance, oracle, _best_route(oracle, "R1", ["T001", "T002"])


def test_plan_of_oracle_transitions_passes_verify(planned):
    instance, oracle, route = planned
    legs, ttc = _legs(oracle, instance, "R1", route)
    plan = Plan(instance.name, ttc, (RigPlan("R1", tuple(legs)),), {"name": "motion-test"})
    assert verify(instance, plan) == []
    # the move along the row is the straight reverse into the next hole
    assert route[1].heading == route[2].heading
    moves = [leg for leg in legs if isinstance(leg, Move)]
    assert np.all(moves[1].path[:, 4] == -1)


def test_verify_catches_a_corrupted_oracle_path(planned):
    instance, oracle, route = planned
    legs, ttc = _legs(oracle, instance, "R1", route)
    bad = list(legs)
    m = bad[4]
    p = m.path.copy()
    p[len(p) // 2:, 0] -= 0.5 * (p[len(p) // 2, 0] - p[len(p) // 2 - 1, 0]) + 1.0  # time jumps back
    bad[4] = Move(m.origin, m.dest, p)
    plan = Plan(instance.name, ttc, (RigPlan("R1", tuple(bad)),), {"name": "motion-test"})
    assert verify(instance, plan)
