"""The CP-SAT formulation: one ``add_<family>`` function per constraint family.

Variables (all times in model units, :mod:`.scaling`):

- routes: per rig r one circuit over a depot node (its start and park poses)
  and the holes r may drill; ``x[r, a, b]`` is the arc a -> b (``START``,
  ``PARK`` or a target id), ``skip[r, j]`` the self-loop of a hole r does not
  drill, ``x[r, START, PARK]`` the depot self-loop of a rig that drills nothing;
- headings: ``h[j, b]`` hole j is approached with grid heading b (exactly one);
- transitions: ``o`` one literal per :class:`~.arcs.Option`; the options of an
  arc sum to its use and imply the headings at both ends;
- times per hole j: ``mstart`` (motion towards j starts), ``arr`` (arrival),
  ``lvl`` (level start), ``ds``/``de`` (drill start/end), ``dep`` (de-level
  end), ``leave`` (the rig starts moving away); per rig ``lstart`` (leaves its
  start pose), ``pstart`` (starts its park leg), ``park`` (arrives at park);
  ``ttc`` the latest park arrival.

A rig stands still between legs (on the hole, or on its start pose), so waits
are the slack between ``arr`` and ``lvl`` and between ``dep`` and ``leave``.

Lazy cuts (:class:`Cut`) forbid two occupancy items (a motion, a dwell, a start
or park stand) from overlapping in time. The model is rebuilt from data on each
lazy iteration (options, cuts), so a re-planned transition simply becomes a
further option.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

from ortools.sat.python import cp_model

from ..instance import Instance
from . import scaling
from .arcs import Arcs, Option
from .space import Space

START, PARK = "start", "park"
COST_WEIGHT = 10  #: objective = COST_WEIGHT * TTC + total travel time (a small tie-breaker)


@dataclass(frozen=True)
class Item:
    """An occupancy item of the model: ``("move", scope, option name)``, ``("dwell", j, b)``,
    ``("start", r)``, ``("park", r)`` or ``("direct", r)``."""

    kind: str
    a: str
    b: str | int = ""


@dataclass(frozen=True)
class Cut:
    """Items ``first`` and ``second`` (of different rigs) must not overlap in time (gap >= 1 unit).

    ``first_window`` / ``second_window`` (units from the start of a motion item, None: the whole
    item): only that stretch of the motion is kept apart (the sweep pieces that meet the other)."""

    first: Item
    second: Item
    first_window: tuple[int, int] | None = None
    second_window: tuple[int, int] | None = None


@dataclass(frozen=True)
class PileCut:
    """Item ``item`` must be over before hole ``target``'s drilling ends."""

    item: Item
    target: str


@dataclass(frozen=True)
class Ban:
    """Item ``item`` (a motion option) must not be used (a nogood)."""

    item: Item


@dataclass
class PlanModel:
    """A built CP-SAT model and its variables, keyed as in the module docstring."""

    instance: Instance
    arcs: Arcs
    space: Space
    horizon: int
    model: cp_model.CpModel = field(default_factory=cp_model.CpModel)
    x: dict[tuple[str, str, str], cp_model.IntVar] = field(default_factory=dict)
    skip: dict[tuple[str, str], cp_model.IntVar] = field(default_factory=dict)
    h: dict[tuple[str, int], cp_model.IntVar] = field(default_factory=dict)
    o: dict[tuple[str, str], cp_model.IntVar] = field(default_factory=dict)
    option: dict[tuple[str, str], Option] = field(default_factory=dict)
    t: dict[str, dict[str, cp_model.IntVar]] = field(default_factory=dict)
    r: dict[str, dict[str, cp_model.IntVar]] = field(default_factory=dict)
    ttc: cp_model.IntVar | None = None
    travel: list = field(default_factory=list)
    candidates: dict[str, list[str]] = field(default_factory=dict)
    dwell_u: dict[tuple[str, str], tuple[int, int, int]] = field(default_factory=dict)
    stays: dict[str, bool] = field(default_factory=dict)
    zones: dict[str, set[str]] | None = None

    # -- helpers --------------------------------------------------------------------
    def assigned(self, rig: str, j: str):
        """Literal: rig drills hole j (a constant false when it may not)."""
        s = self.skip.get((rig, j))
        return s.Not() if s is not None else self.model.new_constant(0)

    def rig_scope(self, rig: str) -> str:
        return self.arcs.group_of[rig]

    def item_interval(self, item: Item):
        """(start expr, end expr, enforcement literals) of an occupancy item."""
        if item.kind == "dwell":
            return self.t[item.a]["arr"], self.t[item.a]["leave"], [self.h[(item.a, int(item.b))]]
        if item.kind == "start":
            return 0, self.r[item.a]["lstart"], []
        if item.kind == "park":
            return self.r[item.a]["park"], self.horizon + 1, []
        if item.kind == "direct":
            return self.r[item.a]["pstart"], self.r[item.a]["park"], [self.x[(item.a, START, PARK)]]
        if item.kind == "move":
            opt = self.option[(item.a, str(item.b))]
            lit = self.o[(item.a, str(item.b))]
            if opt.dest.is_hole:
                tj = self.t[opt.dest.ref]
                return tj["mstart"], tj["arr"], [lit]
            rr = self.r[opt.dest.ref]
            return rr["pstart"], rr["park"], [lit]
        raise ValueError(f"unknown item kind {item.kind!r}")

    def has_item(self, item: Item) -> bool:
        if item.kind == "move":
            return (item.a, str(item.b)) in self.o
        if item.kind == "dwell":
            return (item.a, int(item.b)) in self.h
        if item.kind == "direct":
            return (item.a, START, PARK) in self.x
        return item.a in self.r


# ---------------------------------------------------------------------------------------
# families
# ---------------------------------------------------------------------------------------

def add_times(pm: PlanModel) -> None:
    """Time variables of holes and rigs, and the TTC, on [0, horizon]."""
    m, H = pm.model, pm.horizon
    for t in pm.instance.targets:
        pm.t[t.id] = {k: m.new_int_var(0, H, f"{k}_{t.id}")
                      for k in ("mstart", "arr", "lvl", "ds", "de", "dep", "leave")}
    for rig in pm.instance.rigs:
        pm.r[rig.id] = {k: m.new_int_var(0, H, f"{k}_{rig.id}") for k in ("lstart", "pstart", "park")}
    pm.ttc = m.new_int_var(0, H, "ttc")


def add_routes(pm: PlanModel) -> None:
    """One circuit per rig (depot = start/park) with self-loops for holes it skips;
    every hole on exactly one route; forbidden holes never on a rig's route; with zones
    (large benches), a rig's route only visits the holes of its zone."""
    m, inst, arcs = pm.model, pm.instance, pm.arcs
    for rig in inst.rigs:
        r, g = rig.id, arcs.group_of[rig.id]
        cand = [t.id for t in inst.targets if inst.may_drill(r, t.id) and arcs.headings[t.id]
                and (pm.zones is None or t.id in pm.zones.get(r, ()))]
        pm.candidates[r] = cand
        node = {tid: k + 1 for k, tid in enumerate(cand)}
        arcs_list = []
        for tid in cand:
            s = m.new_bool_var(f"skip_{r}_{tid}")
            pm.skip[(r, tid)] = s
            arcs_list.append((node[tid], node[tid], s))
            if arcs.start[r].get(tid):
                v = m.new_bool_var(f"x_{r}_{START}_{tid}")
                pm.x[(r, START, tid)] = v
                arcs_list.append((0, node[tid], v))
            if arcs.park[r].get(tid):
                v = m.new_bool_var(f"x_{r}_{tid}_{PARK}")
                pm.x[(r, tid, PARK)] = v
                arcs_list.append((node[tid], 0, v))
        for (i, j), opts in arcs.hole[g].items():
            if opts and i in node and j in node:
                v = m.new_bool_var(f"x_{r}_{i}_{j}")
                pm.x[(r, i, j)] = v
                arcs_list.append((node[i], node[j], v))
        pm.stays[r] = _same_pose(rig.start, rig.park)
        if arcs.direct[r] is not None or pm.stays[r]:
            v = m.new_bool_var(f"x_{r}_{START}_{PARK}")
            pm.x[(r, START, PARK)] = v
            arcs_list.append((0, 0, v))
        m.add_circuit(arcs_list)
    for t in inst.targets:
        lits = [pm.skip[(r.id, t.id)].Not() for r in inst.rigs if (r.id, t.id) in pm.skip]
        m.add_exactly_one(lits)


def add_headings(pm: PlanModel) -> None:
    """Exactly one allowed grid heading per hole."""
    for t in pm.instance.targets:
        lits = []
        for b in pm.arcs.headings[t.id]:
            v = pm.model.new_bool_var(f"h_{t.id}_{b}")
            pm.h[(t.id, b)] = v
            lits.append(v)
        pm.model.add_exactly_one(lits)


def _add_options(pm: PlanModel, scope: str, opts: Iterable[Option], use) -> list:
    m = pm.model
    lits = []
    for opt in opts:
        key = (scope, opt.name)
        if key in pm.o:
            lits.append((pm.o[key], opt))
            continue
        if opt.origin.is_hole and (opt.origin.ref, opt.origin.heading) not in pm.h:
            continue
        if opt.dest.is_hole and (opt.dest.ref, opt.dest.heading) not in pm.h:
            continue
        v = m.new_bool_var(f"o_{scope}_{opt.name}")
        pm.o[key] = v
        pm.option[key] = opt
        for ep in (opt.origin, opt.dest):
            if ep.is_hole:
                m.add_implication(v, pm.h[(ep.ref, ep.heading)])
        pm.travel.append((opt.duration_u, v))
        lits.append((v, opt))
    m.add(sum(v for v, _ in lits) == use)
    return lits


def add_transitions(pm: PlanModel) -> None:
    """Each used arc takes exactly one of its options; an option fixes the motion's duration."""
    m, arcs = pm.model, pm.arcs
    for g, rigs in arcs.groups.items():
        for (i, j), opts in arcs.hole[g].items():
            uses = [pm.x[(r, i, j)] for r in rigs if (r, i, j) in pm.x]
            if not uses:
                continue
            for v, opt in _add_options(pm, g, opts, sum(uses)):
                d = opt.duration_u
                m.add(pm.t[j]["arr"] == pm.t[j]["mstart"] + d).only_enforce_if(v)
            for r in rigs:
                if (r, i, j) in pm.x:
                    m.add(pm.t[j]["mstart"] == pm.t[i]["leave"]).only_enforce_if(pm.x[(r, i, j)])
    for rig in pm.instance.rigs:
        r = rig.id
        for j, opts in arcs.start[r].items():
            if (r, START, j) not in pm.x:
                continue
            for v, opt in _add_options(pm, r, opts, pm.x[(r, START, j)]):
                d = opt.duration_u
                m.add(pm.t[j]["arr"] == pm.t[j]["mstart"] + d).only_enforce_if(v)
            m.add(pm.t[j]["mstart"] == pm.r[r]["lstart"]).only_enforce_if(pm.x[(r, START, j)])
        for i, opts in arcs.park[r].items():
            if (r, i, PARK) not in pm.x:
                continue
            for v, opt in _add_options(pm, r, opts, pm.x[(r, i, PARK)]):
                d = opt.duration_u
                m.add(pm.r[r]["park"] == pm.r[r]["pstart"] + d).only_enforce_if(v)
            m.add(pm.r[r]["pstart"] == pm.t[i]["leave"]).only_enforce_if(pm.x[(r, i, PARK)])
        if (r, START, PARK) in pm.x:
            e = pm.x[(r, START, PARK)]
            direct = arcs.direct[r]
            d = 0 if pm.stays[r] or direct is None else direct.duration_u
            m.add(pm.r[r]["pstart"] == pm.r[r]["lstart"]).only_enforce_if(e)
            m.add(pm.r[r]["park"] == pm.r[r]["pstart"] + d).only_enforce_if(e)
            if d:
                pm.travel.append((d, e))


def add_timing(pm: PlanModel) -> None:
    """Dwell on each hole (level, drill, de-level at nominal durations rounded up) after arrival;
    the rig leaves after de-levelling; TTC is the latest park arrival."""
    m, inst = pm.model, pm.instance
    for t in inst.targets:
        tj = pm.t[t.id]
        m.add(tj["lvl"] >= tj["arr"])
        m.add(tj["leave"] >= tj["dep"])
        m.add(tj["arr"] >= tj["mstart"] + 1)
        per_rig = {}
        for rig in inst.rigs:
            if (rig.id, t.id) not in pm.skip:
                continue
            mod = inst.models[rig.model]
            per_rig[rig.id] = (scaling.up(mod.level_s), scaling.up(inst.drill_time(t.id, mod)),
                               scaling.up(mod.delevel_s))
            pm.dwell_u[(rig.id, t.id)] = per_rig[rig.id]
        variants = set(per_rig.values())
        for rid, (lv, dr, dl) in per_rig.items():
            lits = [] if len(variants) == 1 else [pm.assigned(rid, t.id)]
            m.add(tj["ds"] == tj["lvl"] + lv).only_enforce_if(lits)
            m.add(tj["de"] == tj["ds"] + dr).only_enforce_if(lits)
            m.add(tj["dep"] == tj["de"] + dl).only_enforce_if(lits)
            if len(variants) == 1:
                break
    for rig in inst.rigs:
        rr = pm.r[rig.id]
        m.add(rr["pstart"] >= rr["lstart"])
        m.add(pm.ttc >= rr["park"])


def add_piles(pm: PlanModel) -> None:
    """A motion or a stand whose footprint touches hole k's pile is over before k's drilling ends."""
    m = pm.model
    for key, v in pm.o.items():
        opt = pm.option[key]
        end = pm.t[opt.dest.ref]["arr"] if opt.dest.is_hole else pm.r[opt.dest.ref]["park"]
        for k in opt.touches:
            m.add(end <= pm.t[k]["de"]).only_enforce_if(v)
    for g, touches in pm.arcs.dwell_touches.items():
        for (j, b), hit in touches.items():
            if (j, b) not in pm.h:
                continue
            for k in hit:
                m.add(pm.t[j]["leave"] <= pm.t[k]["de"]).only_enforce_if(pm.h[(j, b)])
    for (r, kind), hit in pm.space.pose_piles.items():
        if kind == "start":
            for k in hit:
                m.add(pm.r[r]["lstart"] <= pm.t[k]["de"])


def add_disjoint(pm: PlanModel, first, second, lits: list, name: str, gap: int = 1) -> None:
    """Under ``lits``: interval ``first`` (start, end) and ``second`` do not overlap (gap units apart)."""
    m = pm.model
    p = m.new_bool_var(f"ord_{name}")
    m.add(first[1] + gap <= second[0]).only_enforce_if([*lits, p])
    m.add(second[1] + gap <= first[0]).only_enforce_if([*lits, p.Not()])


def add_coordination(pm: PlanModel) -> None:
    """Eager coordination: stands of different rigs on holes (from the start of the motion towards
    the hole to the departure) whose footprints overlap are disjoint in time; so are holes and the
    start / park footprints of other rigs, and start against park footprints."""
    m = pm.model
    ov: dict[tuple[str, str], cp_model.IntVar] = {}
    for (i, a, j, b) in sorted(pm.space.dwell_pairs):
        if (i, a) not in pm.h or (j, b) not in pm.h:
            continue
        v = ov.get((i, j))
        if v is None:
            v = ov[(i, j)] = m.new_bool_var(f"ov_{i}_{j}")
        m.add_bool_or([pm.h[(i, a)].Not(), pm.h[(j, b)].Not(), v])
    for (i, j), v in ov.items():
        ti, tj = pm.t[i], pm.t[j]
        add_disjoint(pm, (ti["mstart"], ti["leave"]), (tj["mstart"], tj["leave"]), [v], f"{i}_{j}", gap=0)
    for (r, kind), hits in pm.space.pose_dwell.items():
        for (j, b) in sorted(hits):
            if (j, b) not in pm.h:
                continue
            lits = [pm.h[(j, b)]]
            if (r, j) in pm.skip:
                lits.append(pm.skip[(r, j)])
            if kind == "start":
                m.add(pm.t[j]["arr"] >= pm.r[r]["lstart"] + 1).only_enforce_if(lits)
            else:
                m.add(pm.t[j]["leave"] + 1 <= pm.r[r]["park"]).only_enforce_if(lits)
    for (r1, k1, r2, k2) in sorted(pm.space.pose_pairs):
        if k1 == "start" and k2 == "park":
            m.add(pm.r[r2]["park"] >= pm.r[r1]["lstart"] + 1)
        elif k1 == "park" and k2 == "start":
            m.add(pm.r[r1]["park"] >= pm.r[r2]["lstart"] + 1)


def add_rules(pm: PlanModel) -> None:
    """``drill_last``: such holes start drilling no earlier than every other hole.
    (``forbid`` and ``headings`` shape the route and heading variables themselves.)"""
    last = set(pm.instance.rules.drill_last)
    others = [t.id for t in pm.instance.targets if t.id not in last]
    for k in last:
        for j in others:
            pm.model.add(pm.t[k]["ds"] >= pm.t[j]["ds"])


def add_cuts(pm: PlanModel, cuts: Iterable[Cut | PileCut | Ban]) -> int:
    """Post lazy cuts (no-overlaps, pile deadlines, bans); returns how many applied (cuts on items
    the model does not have are skipped)."""
    n = 0
    for c, cut in enumerate(cuts):
        if isinstance(cut, Ban):
            if pm.has_item(cut.item) and cut.item.kind in ("move", "direct"):
                _, _, lits = pm.item_interval(cut.item)
                pm.model.add_bool_or([lit.Not() for lit in lits])
                n += 1
            continue
        if isinstance(cut, PileCut):
            if pm.has_item(cut.item) and cut.target in pm.t:
                _, end, lits = pm.item_interval(cut.item)
                pm.model.add(end <= pm.t[cut.target]["de"]).only_enforce_if(lits)
                n += 1
            continue
        if not (pm.has_item(cut.first) and pm.has_item(cut.second)):
            continue
        s1, e1, l1 = pm.item_interval(cut.first)
        s2, e2, l2 = pm.item_interval(cut.second)
        if cut.first_window is not None:
            s1, e1 = s1 + cut.first_window[0], s1 + cut.first_window[1]
        if cut.second_window is not None:
            s2, e2 = s2 + cut.second_window[0], s2 + cut.second_window[1]
        add_disjoint(pm, (s1, e1), (s2, e2), [*l1, *l2], f"cut{c}")
        n += 1
    return n


def add_objective(pm: PlanModel, lower_bound_u: int) -> None:
    """Minimise COST_WEIGHT * TTC + total travel; TTC >= the relaxation bound and >= each rig's load
    (its dwells, the least motion into each of its holes, its park leg): redundant, for the bound."""
    m = pm.model
    m.add(pm.ttc >= lower_bound_u)
    least_in: dict[tuple[str, str], int] = {}
    for (scope, _), o in pm.option.items():
        if o.dest.is_hole:
            k = (scope, o.dest.ref)
            least_in[k] = min(least_in.get(k, o.duration_u), o.duration_u)
    for rig in pm.instance.rigs:
        r = rig.id
        terms = []
        for j in pm.candidates[r]:
            ins = [least_in[k] for k in ((r, j), (pm.arcs.group_of[r], j)) if k in least_in]
            if not ins:
                continue
            lv, dr, dl = pm.dwell_u[(r, j)]
            terms.append((lv + dr + dl + min(ins), pm.assigned(r, j)))
        outs = [(pm.option[k].duration_u, v) for k, v in pm.o.items()
                if k[0] == r and pm.option[k].dest.kind == "park"]
        if terms:
            m.add(pm.ttc >= sum(c * v for c, v in terms) + sum(c * v for c, v in outs))
    m.minimize(COST_WEIGHT * pm.ttc + sum(c * v for c, v in pm.travel))


def _same_pose(a, b) -> bool:
    import math
    dh = abs((a.heading - b.heading + math.pi) % (2 * math.pi) - math.pi)
    return math.hypot(a.x - b.x, a.y - b.y) <= 0.01 and math.degrees(dh) <= 0.5


def horizon_units(instance: Instance, arcs: Arcs) -> int:
    """A safe horizon (units): every hole's dwell and its longest inbound option one after another,
    plus every rig's longest park leg and start leg, doubled for waits."""
    total = 0
    for t in instance.targets:
        dw = max(scaling.up(m.level_s) + scaling.up(instance.drill_time(t.id, m)) + scaling.up(m.delevel_s)
                 for m in instance.models.values())
        ins = [o.duration_u for g in arcs.hole.values() for (i, j), os in g.items() if j == t.id for o in os]
        ins += [o.duration_u for r in arcs.start.values() for o in r.get(t.id, [])]
        total += dw + (max(ins) if ins else 0)
    for rig in instance.rigs:
        outs = [o.duration_u for os in arcs.park[rig.id].values() for o in os]
        d = arcs.direct[rig.id]
        total += max(outs + ([d.duration_u] if d else []) + [0])
    return 2 * total + 100


def build_model(instance: Instance, arcs: Arcs, space: Space, *, cuts: Iterable[Cut] = (),
                lower_bound_u: int = 0, horizon: int | None = None,
                zones: dict[str, set[str]] | None = None, fixed: dict[str, int] | None = None) -> PlanModel:
    """Build the whole model: every family, then the lazy cuts found so far, then the objective.
    ``zones`` (rig -> hole ids) restricts each rig's route to its zone (a decomposition of large
    benches; the model is then a restriction, its solutions still valid plans). ``fixed`` (variable
    name -> value) pins route, heading and option variables: the constructive first stages."""
    pm = PlanModel(instance, arcs, space, horizon if horizon is not None else horizon_units(instance, arcs),
                   zones=zones)
    add_times(pm)
    add_headings(pm)
    add_routes(pm)
    add_transitions(pm)
    add_timing(pm)
    add_piles(pm)
    add_coordination(pm)
    add_rules(pm)
    pm.stats_cuts = add_cuts(pm, cuts)  # type: ignore[attr-defined]
    add_objective(pm, lower_bound_u)
    if fixed:
        for group in (pm.x, pm.skip, pm.h, pm.o):
            for v in group.values():
                if v.name in fixed:
                    pm.model.add(v == fixed[v.name])
    return pm
