"""The motion options the CP-SAT model chooses from, read from the motion oracle.

An :class:`Option` is one oracle transition between two endpoints (a hole with a
grid heading, a rig's start or park pose), with its duration in model units
(rounded up, :mod:`.scaling`) and the holes whose piles it touches (its
*hit-set*, without its origin, whose pile the rig may back out of, and without
its destination, whose pile does not exist yet). Holes of rigs of one rig
model share their hole-to-hole options; start and park options are per rig.
The lazy loop adds re-planned transitions as further alternatives of the same
endpoint pair (``alt`` > 0).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle, Transition
from . import scaling


@dataclass(frozen=True)
class Option:
    """One transition the model may use: endpoints, alternative index, duration (units), hit-set."""

    origin: Endpoint
    dest: Endpoint
    alt: int
    duration_u: int
    touches: frozenset[str]
    transition: Transition

    @property
    def name(self) -> str:
        def e(p: Endpoint) -> str:
            return f"{p.ref}.{p.heading}" if p.is_hole else f"{p.kind}.{p.ref}"
        return f"{e(self.origin)}>{e(self.dest)}#{self.alt}"


def make_option(tr: Transition, alt: int) -> Option:
    """An :class:`Option` from an oracle transition (durations at least one unit)."""
    drop = {p.ref for p in (tr.origin, tr.dest) if p.is_hole}
    return Option(tr.origin, tr.dest, alt, max(1, scaling.up(tr.duration_s)),
                  frozenset(tr.touches) - drop, tr)


def heading_indices(instance: Instance, target_id: str) -> tuple[int, ...]:
    """Grid indices of the headings allowed at a hole (after ``rules.headings``)."""
    out = []
    for h in instance.allowed_headings_deg(target_id):
        k = instance.settings.grid_index(h)
        if k is not None:
            out.append(k)
    return tuple(sorted(set(out)))


@dataclass
class Arcs:
    """Every option of an instance, indexed the way the model reads them.

    ``groups``: rig model name -> rig ids; ``hole[g][(i, j)]``: options between
    holes i and j for group g; ``start[r][j]`` / ``park[r][i]``: a rig's start
    and park legs; ``direct[r]``: its start -> park option (None when the oracle
    found none; a rig whose start is its park needs none); ``dwell_touches[g][(j, b)]``:
    holes whose piles the footprint standing on hole j with heading b touches.
    """

    groups: dict[str, tuple[str, ...]]
    group_of: dict[str, str]
    headings: dict[str, tuple[int, ...]]
    hole: dict[str, dict[tuple[str, str], list[Option]]]
    start: dict[str, dict[str, list[Option]]]
    park: dict[str, dict[str, list[Option]]]
    direct: dict[str, Option | None]
    dwell_touches: dict[str, dict[tuple[str, int], frozenset[str]]]
    replanned: dict[tuple[str, Endpoint, Endpoint, frozenset[str]], Option | None] = field(default_factory=dict)

    def options_of_rig(self, rig_id: str):
        """Every option rig ``rig_id`` may drive (hole-hole of its group, its start, park, direct)."""
        g = self.group_of[rig_id]
        for opts in self.hole[g].values():
            yield from opts
        for opts in self.start[rig_id].values():
            yield from opts
        for opts in self.park[rig_id].values():
            yield from opts
        if self.direct[rig_id] is not None:
            yield self.direct[rig_id]

    def scope(self, rig_id: str, o: Endpoint, d: Endpoint) -> str:
        """Whose options a motion of rig ``rig_id`` from ``o`` to ``d`` is among: its rig group's
        between two holes (the rigs of one model share them), the rig's own for start and park legs."""
        return self.group_of[rig_id] if o.is_hole and d.is_hole else rig_id

    def arc_list(self, scope: str, o: Endpoint, d: Endpoint) -> list[Option]:
        """The (mutable) option list of the arc from ``o`` to ``d``: hole arcs by rig group
        ``scope``, legs from the start (keyed by ``d.ref``) and to the park (keyed by ``o.ref``) by
        rig ``scope``."""
        if o.is_hole and d.is_hole:
            return self.hole[scope].setdefault((o.ref, d.ref), [])
        if o.kind == "start":
            return self.start[scope].setdefault(d.ref, [])
        return self.park[scope].setdefault(o.ref, [])

    def add(self, scope: str, tr: Transition) -> tuple[Option, bool]:
        """Add the oracle's transition ``tr`` as an option of its arc (see :meth:`arc_list`): the
        option, and whether it is new; an equal option (same endpoints, duration and touched piles)
        already there is returned instead."""
        lst = self.arc_list(scope, tr.origin, tr.dest)
        new = make_option(tr, len(lst))
        for x in lst:
            if x.origin == new.origin and x.dest == new.dest and x.duration_u == new.duration_u \
                    and x.touches == new.touches:
                return x, False
        lst.append(new)
        return new, True

    def count(self) -> int:
        n = sum(len(o) for g in self.hole.values() for o in g.values())
        n += sum(len(o) for r in self.start.values() for o in r.values())
        n += sum(len(o) for r in self.park.values() for o in r.values())
        return n


def build_arcs(instance: Instance, oracle: MotionOracle) -> Arcs:
    """Read the oracle's transition tables into :class:`Arcs` (holes off the heading rules dropped)."""
    headings = {t.id: heading_indices(instance, t.id) for t in instance.targets}
    groups: dict[str, list[str]] = {}
    for rig in instance.rigs:
        groups.setdefault(rig.model, []).append(rig.id)
    group_of = {r: g for g, rs in groups.items() for r in rs}

    def allowed(p: Endpoint) -> bool:
        return not p.is_hole or p.heading in headings.get(p.ref, ())

    hole: dict[str, dict[tuple[str, str], list[Option]]] = {}
    dwell: dict[str, dict[tuple[str, int], frozenset[str]]] = {}
    start: dict[str, dict[str, list[Option]]] = {}
    park: dict[str, dict[str, list[Option]]] = {}
    direct: dict[str, Option | None] = {}
    for g, rigs in groups.items():
        hole[g] = {}
        dwell[g] = {}
        for n, rid in enumerate(rigs):
            table = oracle.table(rid)
            start[rid], park[rid], direct[rid] = {}, {}, None
            for (o, d), tr in table.transitions.items():
                if not (allowed(o) and allowed(d)):
                    continue
                if o.is_hole and d.is_hole:
                    if n == 0 and o.ref != d.ref:
                        hole[g].setdefault((o.ref, d.ref), []).append(make_option(tr, 0))
                elif o.kind == "start" and o.ref == rid and d.is_hole:
                    start[rid].setdefault(d.ref, []).append(make_option(tr, 0))
                elif o.is_hole and d.kind == "park" and d.ref == rid:
                    park[rid].setdefault(o.ref, []).append(make_option(tr, 0))
                elif o.kind == "start" and o.ref == rid and d.kind == "park" and d.ref == rid:
                    direct[rid] = make_option(tr, 0)
            if direct[rid] is None:
                tr = oracle.transition(rid, Endpoint.start(rid), Endpoint.park(rid))
                direct[rid] = make_option(tr, 0) if tr is not None else None
            if n == 0:
                for ep, hit in table.dwell_touches.items():
                    if ep.is_hole and allowed(ep):
                        dwell[g][(ep.ref, ep.heading)] = frozenset(hit) - {ep.ref}
    return Arcs({g: tuple(r) for g, r in groups.items()}, group_of, headings, hole, start, park, direct, dwell)


def prune_options(arcs: Arcs, max_total: int) -> int:
    """Keep at most ``k`` options per (arc, origin heading), the fastest, with ``k`` the largest
    that keeps the hole-to-hole options under ``max_total``; returns ``k`` (0: nothing pruned).

    The model stays a restriction of the bench (any solution is still a valid plan), only with
    fewer heading pairs to choose from; every origin heading keeps its fastest continuations.
    """
    total = sum(len(o) for g in arcs.hole.values() for o in g.values())
    if total <= max_total:
        return 0
    per: dict[tuple[str, tuple[str, str], int], list[Option]] = {}
    for g, table in arcs.hole.items():
        for key, opts in table.items():
            for o in opts:
                per.setdefault((g, key, o.origin.heading), []).append(o)
    k = max(1, max(len(v) for v in per.values()))
    while k > 1 and sum(min(k, len(v)) for v in per.values()) > max_total:
        k -= 1
    for g, table in arcs.hole.items():
        for key in table:
            kept = []
            for a in sorted({o.origin.heading for o in table[key]}):
                group = sorted(per[(g, key, a)], key=lambda o: (o.duration_u, len(o.touches)))
                kept += group[:k]
            table[key] = kept
    return k
