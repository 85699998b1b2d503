"""The routing's first routes (:mod:`.route`): a balanced assignment of strips across the bench, and
routes repaired after the lazy loop bans a rig from a hole. Straight-line geometry only (metres); the
routing's local search does the rest.
"""
from __future__ import annotations

import itertools
import math
from typing import Callable

import numpy as np

from ..instance import Instance


def strips(inst: Instance, may: Callable[[str, str], bool]) -> dict[str, list[str]]:
    """A balanced first assignment: the holes in strips across the bench's principal axis, one
    contiguous strip of near-equal work per rig, strips given to rigs by the permutation with the
    shortest straight start and park legs, each strip toured by nearest neighbour from the end
    nearer the rig's start; forbidden holes moved to the nearest allowed rig, drill-last holes
    put last. ``may(rig, hole)``: whether the rig may drill the hole."""
    rigs = [r.id for r in inst.rigs]
    ids = [t.id for t in inst.targets]
    xy = np.array([[t.x, t.y] for t in inst.targets], dtype=float)
    if not ids:
        return {r: [] for r in rigs}
    c = xy - xy.mean(axis=0)
    axis = np.linalg.svd(c, full_matrices=False)[2][0] if len(ids) > 1 else np.array([1.0, 0.0])
    order = list(np.argsort(c @ axis, kind="stable"))
    model = inst.model_of(rigs[0])
    work = np.array([inst.dwell_time(t, model) for t in ids])
    total, acc, strips, cur = work.sum(), 0.0, [], []
    for k in order:
        cur.append(int(k))
        acc += work[k]
        if acc >= total * (len(strips) + 1) / len(rigs) - 1e-9 and len(strips) < len(rigs) - 1:
            strips.append(cur)
            cur = []
    strips.append(cur)
    strips += [[] for _ in range(len(rigs) - len(strips))]

    def leg(r: str, strip: list[int]) -> float:
        if not strip:
            return 0.0
        rg = inst.rig(r)
        p = xy[strip]
        return float(np.hypot(p[:, 0] - rg.start.x, p[:, 1] - rg.start.y).min()
                     + np.hypot(p[:, 0] - rg.park.x, p[:, 1] - rg.park.y).min())
    perms = itertools.permutations(range(len(rigs))) if len(rigs) <= 6 else [tuple(range(len(rigs)))]
    best = min(perms, key=lambda pm: sum(leg(rigs[q], strips[s]) + 1e6 * sum(
        not may(rigs[q], ids[k]) for k in strips[s]) for s, q in enumerate(pm)))
    own = {rigs[q]: list(strips[s]) for s, q in enumerate(best)}
    for r in rigs:  # forbidden holes to the allowed rig whose strip is nearest
        for k in [k for k in own[r] if not may(r, ids[k])]:
            ok = [q for q in rigs if may(q, ids[k])]
            if not ok:
                continue
            own[r].remove(k)
            to = min(ok, key=lambda q: min((float(np.hypot(*(xy[k] - xy[p]))) for p in own[q]), default=1e9))
            own[to].append(k)
    last = set(inst.rules.drill_last)
    out = {}
    for r in rigs:
        rg = inst.rig(r)
        left = set(own[r])
        here = np.array([rg.start.x, rg.start.y])
        tour = []
        while left:
            k = min(left, key=lambda q: (ids[q] in last, float(np.hypot(*(xy[q] - here)))))
            tour.append(ids[k])
            left.discard(k)
            here = xy[k]
        out[r] = tour
    return out


def repaired(inst: Instance, routes: dict[str, list[str]], may: Callable[[str, str], bool]) -> dict[str, list[str]]:
    """``routes`` with each hole a rig may no longer drill moved next to the nearest hole of a
    rig that may (drill-last holes kept at the ends; ``may`` as in :func:`strips`)."""
    pos = {t.id: (t.x, t.y) for t in inst.targets}
    out = {r.id: list(routes.get(r.id, [])) for r in inst.rigs}
    last = set(inst.rules.drill_last)
    for r in list(out):
        for h in [h for h in out[r] if not may(r, h)]:
            ok = [q for q in out if may(q, h)]
            if not ok:
                continue
            out[r].remove(h)
            q, i = min(((q, i) for q in ok for i in range(len(out[q]) + 1)),
                       key=lambda qi: math.dist(pos[h], pos[out[qi[0]][qi[1] - 1]]) if qi[1] else 1e9)
            if h not in last:
                i = min(i, len([x for x in out[q] if x not in last]))
            else:
                i = len(out[q])
            out[q].insert(i, h)
    return out
