"""Why a bench cannot be planned: reasons read off the motion tables, each "no motion" reason
confirmed by single oracle queries first (what they find becomes an option).

A reason names the hole or rig at fault and what is missing, in words a planner can act on.
"""
from __future__ import annotations

from typing import Callable

from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle
from .arcs import Arcs
from .model import _same_pose
from .space import Space


CONFIRM_NEIGHBOURS = 3  #: nearest holes asked (every heading pair) before a hole is declared unreachable
BOXED_LAST_MAX = 3  #: drill-last holes checked for a way out (more: not checked)
BOXED_QUERIES = 16  #: oracle queries per drill-last hole at most (more needed: not checked, not reported)
FINAL_QUERIES = 40  #: oracle queries at most for the final drill-last hole (more needed: not checked)


def _nearest(instance: Instance, x: float, y: float, keep: Callable) -> list:
    """The ``CONFIRM_NEIGHBOURS`` targets nearest (x, y) (m) among those ``keep`` accepts."""
    return sorted((t for t in instance.targets if keep(t)),
                  key=lambda t: (t.x - x) ** 2 + (t.y - y) ** 2)[:CONFIRM_NEIGHBOURS]


def _confirm(instance: Instance, oracle: MotionOracle, arcs: Arcs, tid: str, onto: bool) -> bool:
    """Single oracle queries (never pruned, the planner's full tiers) for a motion onto (``onto``)
    or away from hole ``tid``: from / to the start or park pose of every rig that may drill it and
    the nearest holes, every heading; the first one found becomes an option and ends the search."""
    rigs = [r.id for r in instance.rigs if instance.may_drill(r.id, tid)]
    me = instance.target(tid)
    near = _nearest(instance, me.x, me.y, lambda t: t.id != tid)
    for b in arcs.headings[tid]:
        here = Endpoint.hole(tid, b)
        for r in rigs:
            pose = Endpoint.start(r) if onto else Endpoint.park(r)
            tr = oracle.transition(r, pose, here) if onto else oracle.transition(r, here, pose)
            if tr is not None:
                arcs.add(r, tr)
                return True
        for g, members in arcs.groups.items():
            r = next((q for q in members if q in rigs), None)
            if r is None:
                continue
            for other in near:
                for a in arcs.headings[other.id]:
                    there = Endpoint.hole(other.id, a)
                    tr = oracle.transition(r, there, here) if onto else oracle.transition(r, here, there)
                    if tr is not None:
                        arcs.add(g, tr)
                        return True
    return False


def diagnose(instance: Instance, arcs: Arcs, space: Space, oracle: MotionOracle | None = None) -> list[str]:
    """Reasons why no plan can exist (empty when none is seen).

    Read off the oracle's tables, which are pruned (neighbour arcs only, table tiers, heading pairs
    far slower than an arc's best dropped); with ``oracle``, every "no motion" reason is confirmed
    by single queries first (:func:`_confirm`; what they find becomes options) and kept only when
    they find nothing either."""
    reasons: list[str] = []
    for t in instance.targets:
        if not arcs.headings[t.id]:
            reasons.append(f"hole {t.id}: none of its allowed approach headings is on the heading grid (rules.headings)")
            continue
        rigs = [r.id for r in instance.rigs if instance.may_drill(r.id, t.id)]
        into = any(arcs.start[r].get(t.id) for r in rigs) or any(
            j == t.id and opts for g in arcs.hole.values() for (i, j), opts in g.items())
        out = any(arcs.park[r].get(t.id) for r in rigs) or any(
            i == t.id and opts for g in arcs.hole.values() for (i, j), opts in g.items())
        if not into and (oracle is None or not _confirm(instance, oracle, arcs, t.id, onto=True)):
            reasons.append(f"hole {t.id}: no rig can drive onto it at any heading (check the geofence, obstacles and rules around it)")
        if not out and (oracle is None or not _confirm(instance, oracle, arcs, t.id, onto=False)):
            reasons.append(f"hole {t.id}: no rig can leave it at any heading once drilled (check the room around it)")
    boxed = _boxed_in_last(instance, oracle, arcs)
    reasons += boxed or _no_final_hole(instance, oracle, arcs)
    for rig in instance.rigs:
        if not any(arcs.park[rig.id].values()) and arcs.direct[rig.id] is None \
                and not _same_pose(rig.start, rig.park) and not _park_confirmed(instance, oracle, arcs, rig.id):
            reasons.append(f"rig {rig.id}: it cannot reach its park pose from its start or from any hole near it (check the park pose)")
        hit = space.pose_piles.get((rig.id, "park"), frozenset())
        if hit:
            reasons.append(f"rig {rig.id}: standing on its park pose it would cover the pile of hole(s) {', '.join(sorted(hit))}")
    return reasons


def _park_confirmed(instance: Instance, oracle: MotionOracle | None, arcs: Arcs, rig_id: str) -> bool:
    """Whether single queries find a park leg of ``rig_id`` from one of the holes nearest its park
    pose (every heading); the first one found becomes an option."""
    if oracle is None:
        return False
    park = instance.rig(rig_id).park
    near = _nearest(instance, park.x, park.y, lambda t: instance.may_drill(rig_id, t.id))
    for t in near:
        for a in arcs.headings[t.id]:
            tr = oracle.transition(rig_id, Endpoint.hole(t.id, a), Endpoint.park(rig_id))
            if tr is not None:
                arcs.add(rig_id, tr)
                return True
    return False


def _boxed_in_last(instance: Instance, oracle: MotionOracle | None, arcs: Arcs) -> list[str]:
    """The drill-last holes no rig can leave once every other hole is drilled: from none of their
    headings does a rig allowed to drill them find a motion to its park pose (or, with a few
    drill-last holes, to another of them) around the piles of all the holes not drilled last (each of
    those is a pile by then or has a rig standing on it). Single oracle queries, the first one found
    ends the search of a hole; a table motion clear of the piles settles it first, and a hole that
    would take more than ``BOXED_QUERIES`` queries is not checked (not reported)."""
    last = list(instance.rules.drill_last)
    if oracle is None or not last or len(last) > BOXED_LAST_MAX:
        return []
    piles = frozenset(t.id for t in instance.targets) - set(last)
    grid = instance.settings.heading_grid_deg()
    out = []
    for h in last:
        rigs = [r.id for r in instance.rigs if instance.may_drill(r.id, h)]
        queries = [(r, a, d) for r in rigs for a in arcs.headings[h]
                   for d in [Endpoint.park(r)] + [Endpoint.hole(g, b) for g in last
                                                  if g != h and instance.may_drill(r, g) for b in arcs.headings[g]]]
        # settled by a table motion to the park pose clear of those piles, else by the queries (too
        # many of them: not settled, not reported)
        found = _clear_park_leg(arcs, rigs, h, piles) or len(queries) > BOXED_QUERIES \
            or any(oracle.transition(r, Endpoint.hole(h, a), d, piles) is not None for r, a, d in queries)
        if rigs and not found:
            heads = ", ".join(f"{grid[a]:g}" for a in arcs.headings[h])
            out.append(f"hole {h}: it must be drilled last (rules.drill_last), but from none of its headings "
                       f"({heads} deg) can a rig leave it for its park pose around the piles of the holes drilled "
                       "before it (free a way out: another drill-last hole, other headings, or move the park pose)")
    return out


def _clear_park_leg(arcs: Arcs, rigs: list[str], hole: str, piles: frozenset[str]) -> bool:
    """Whether the tables hold a motion from ``hole`` to the park pose of one of ``rigs`` touching none of
    ``piles``."""
    return any(not (o.touches & piles) for r in rigs for o in arcs.park[r].get(hole, []))


def _no_final_hole(instance: Instance, oracle: MotionOracle | None, arcs: Arcs) -> list[str]:
    """The drill-last holes of which none can be the last hole drilled. When the last one is drilled,
    every other hole is a pile (each ended its drilling before), and its rig goes to park: so from
    one of them, at an allowed heading, a rig allowed to drill it must reach its park pose around the
    piles of all the other holes. Single oracle queries (a table motion clear of those piles settles
    it first); more than ``FINAL_QUERIES`` of them: not checked."""
    last = list(instance.rules.drill_last)
    if oracle is None or not last or len(last) > BOXED_LAST_MAX:
        return []
    every = frozenset(t.id for t in instance.targets)
    rigs = {h: [r.id for r in instance.rigs if instance.may_drill(r.id, h)] for h in last}
    queries = [(r, h, a) for h in last for r in rigs[h] for a in arcs.headings[h]]
    if not queries or len(queries) > FINAL_QUERIES:
        return []
    if any(_clear_park_leg(arcs, rigs[h], h, every - {h}) for h in last):
        return []
    if any(oracle.transition(r, Endpoint.hole(h, a), Endpoint.park(r), every - {h}) is not None
           for r, h, a in queries):
        return []
    return [f"holes {', '.join(last)}: they must be drilled last (rules.drill_last), and when the last of them "
            "is drilled every other hole is a pile: from none of them, at any allowed heading, can a rig that "
            "may drill it then reach its park pose around those piles (free a way out: fewer drill-last "
            "holes, other headings, or move a park pose)"]
