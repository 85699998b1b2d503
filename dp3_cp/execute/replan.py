"""Re-planning after a breakdown: the orphaned holes go to the rigs still on the bench.

The CP-SAT planner (:func:`dp3_cp.cp.solve_cp`) plans whole benches from start
poses; it has no entry point for a fleet caught mid-execution. So the
remaining work is posed as a *sub-instance* it can solve.

The joint re-plan (tried first, :func:`joint_instance`, :func:`splice_joint`):
every rig still on the bench that has not started its move to park takes over
where it will be when its current hole is done (:class:`Takeover`): on the hole
it is drilling or moving to, once de-levelled (a start pose on a hole,
``Rig.start_on_hole``: it backs out of it like out of every drilled hole, and
that pile exists), or on its start pose when it has not left it. The targets
are the orphaned holes plus every such rig's holes after its takeover hole;
obstacles are the piles of all other holes. Its plan replaces each rig's legs
after the takeover hole, all shifted to start at one time after every kept
leg's planned end (the sub-plan assumes the rigs start together), so the
plan's order puts every new interval after every kept one; the executive runs
them as soon as their STN predecessors allow. The warm start is the current
plan's remainder with the orphans appended to one rig's (or two rigs') work, or
all to one rig that hands the end of its own work to another
(:func:`warm_start` with :attr:`WarmStart.base`). When the joint re-plan finds
no verified plan, the *append* re-plan below is the fallback:

* targets: the holes of the broken rig whose drilling did not finish
  (including one it was drilling when it broke down);
* rigs: the rigs still on the bench that have not yet started their last move
  (to park), each starting and ending on its own park pose;
* obstacles: the instance's obstacles plus the pile of every other hole (all of
  them exist by the time the new work starts), as polygons circumscribing the
  pile discs.

Re-balancing (when the TTC estimate grows past a threshold) first takes from
the critical rig (the one whose park arrival is latest) the last of the holes it
has not started moving to (as many as cover half its lead over the rig that
finishes first, see the simulator), sends it to park from its last started hole (a path from
the motion oracle, :func:`oracle_park_path`), and re-plans those holes as above
for every rig that can take work, itself included; the result is kept only if
the STN's TTC estimate improves.

The sub-plan is spliced in after each rig's own work: its move to park runs on
into the first new hole (a stand-still on the park pose, long enough for a gear
change, joins the two paths), and the new legs follow, all shifted to start
after the last planned leg of the current plan, so that in the spliced plan's
order every new interval comes after every old one. The executive then runs
the new intervals as soon as their STN predecessors allow, not at those
shifted times.

Planning the sub-instance (:func:`cp_planner`, :func:`search_planner`): the
motion tables of the sub-instance are built first (they do not count against
the re-planning time limit: on bench76 they take longer than the search for a
few holes); then the current plan is the warm start (:func:`warm_start`): its
order of the orphaned holes and its headings on them, driven by one rig still
on the bench (or split in two between two rigs), realised with the oracle
around the piles that exist and verified; the best such plan goes to CP-SAT
as its initial incumbent (``solve_cp(..., initial=...)``), which returns a plan at
least as short. A planner that runs out of time without a plan is asked once
more with twice the time (the tables are kept).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping

import numpy as np

from ..geometry import disc_obstacles
from ..instance import Instance, Pose, Rig, Rules
from ..plan import G, H, PARK, START, T, Activity, Move, Plan, RigPlan


@dataclass(frozen=True)
class WarmStart:
    """What the current plan says of the orphaned holes: the order it drills them in and the heading
    (rad) it drills each at."""

    holes: tuple[str, ...]
    headings: dict[str, float]
    #: per rig, the holes it drills first, in order (its own remaining work; the joint re-plan)
    base: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    @classmethod
    def from_plan(cls, plan: Plan, holes: list[str], base: Mapping[str, tuple[str, ...]] | None = None
                  ) -> "WarmStart":
        """The arrival heading in ``plan`` of each of ``holes`` and of the ``base`` holes (holes the plan
        does not drill get none)."""
        want = set(holes) | {h for hs in (base or {}).values() for h in hs}
        heads = {}
        for rp in plan.rigs:
            for leg in rp.legs:
                if isinstance(leg, Move) and leg.dest in want:
                    heads[leg.dest] = float(leg.path[-1, H])
        return cls(tuple(holes), heads, dict(base or {}))


#: a function planning a sub-instance: (instance, warm start or None) -> plan (or None when it finds none)
Planner = Callable[[Instance, "WarmStart | None"], "Plan | None"]
#: a motion from a hole to a rig's park pose: (rig id, hole id, heading on the hole (rad), piles to avoid)
#: -> path (N, 5) with times from 0 s, or None
ParkPath = Callable[[str, str, float, frozenset], "np.ndarray | None"]


def _remaining(instance: Instance, holes: list[str], rigs: tuple[Rig, ...], no_pile: set[str]) -> Instance:
    """The bench of ``holes`` for ``rigs``: every other hole's pile (but those of ``no_pile``) an obstacle."""
    keep = set(holes)
    others = [t.id for t in instance.targets if t.id not in keep and t.id not in no_pile]
    radius = max(instance.models[r.model].pile_radius for r in rigs)
    obstacles = tuple(instance.obstacles) + disc_obstacles([instance.target(h).x for h in others],
                                                           [instance.target(h).y for h in others], radius)
    ids = [r.id for r in rigs]
    rules = Rules(tuple(h for h in instance.rules.drill_last if h in keep),
                  {r: frozenset(h for h in instance.rules.forbid.get(r, ()) if h in keep) for r in ids
                   if r in instance.rules.forbid},
                  {h: v for h, v in instance.rules.headings.items() if h in keep})
    return replace(instance, name=f"{instance.name}-replan", targets=tuple(instance.target(h) for h in holes),
                   rigs=rigs, obstacles=obstacles, rules=rules, source="")


def sub_instance(instance: Instance, orphans: list[str], rigs: list[str]) -> Instance:
    """The bench of the remaining work: ``orphans`` for ``rigs`` (start = park = their park pose)."""
    new_rigs = tuple(Rig(r, instance.rig(r).model, instance.rig(r).park, instance.rig(r).park) for r in rigs)
    return _remaining(instance, orphans, new_rigs, set())


@dataclass(frozen=True)
class Takeover:
    """Where a rig on the bench is when a joint re-plan takes over its work.

    ``hole``: the hole it stands on once de-levelled (None: it has not left its start pose);
    ``pose``: the bit pose there (m, rad); ``keep``: how many of its legs in the current plan are
    kept (up to that hole's de-levelling); ``free_s``: when those end in the plan (s);
    ``pending``: its holes after ``hole``, in plan order (re-planned).
    """

    rig: str
    hole: str | None
    pose: Pose
    keep: int
    free_s: float
    pending: tuple[str, ...]

    @classmethod
    def of(cls, instance: Instance, plan: Plan, rig: str, last_started: int) -> "Takeover | None":
        """The takeover of ``rig`` whose last started move is leg ``last_started`` of its plan (-1: none);
        None when that move goes to park (nothing left to re-plan)."""
        rp = plan.rig(rig)
        if last_started < 0:
            return cls(rig, None, instance.rig(rig).start, 0, 0.0, tuple(rp.drilled()))
        mv = rp.legs[last_started]
        assert isinstance(mv, Move)
        if mv.dest == PARK:
            return None
        keep = next(i for i in range(last_started, len(rp.legs)) if isinstance(rp.legs[i], Activity)
                    and rp.legs[i].kind == "delevel" and rp.legs[i].target == mv.dest) + 1
        holes = rp.drilled()
        tg = instance.target(mv.dest)
        return cls(rig, mv.dest, Pose(tg.x, tg.y, float(mv.path[-1, H])), keep, float(rp.legs[keep - 1].t_end),
                   tuple(holes[holes.index(mv.dest) + 1:]))


def joint_instance(instance: Instance, orphans: list[str], takeovers: list[Takeover]) -> Instance:
    """The bench of all remaining work: ``orphans`` and every takeover's pending holes, for the rigs of
    ``takeovers``, each starting on its takeover pose (on its hole: ``start_on_hole``) and parking on
    its park pose; the piles of all other holes exist (those of the takeover holes via the rigs)."""
    holes = list(orphans) + [h for tk in takeovers for h in tk.pending if h not in orphans]
    rigs = tuple(Rig(tk.rig, instance.rig(tk.rig).model, tk.pose, instance.rig(tk.rig).park,
                     start_on_hole=tk.hole is not None) for tk in takeovers)
    return _remaining(instance, holes, rigs, {tk.hole for tk in takeovers if tk.hole is not None})


def _shift(leg, dt: float):
    if isinstance(leg, Move):
        p = leg.path.copy()
        p[:, T] += dt
        return Move(leg.origin, leg.dest, p)
    return Activity(leg.kind, leg.target, leg.t_start + dt, leg.t_end + dt)


def splice(instance: Instance, plan: Plan, sub: Plan, after_s: float) -> Plan:
    """``plan`` with the legs of ``sub`` appended after each rig's move to park, from ``after_s`` (s) on."""
    gear_s = max(instance.model_of(r.id).gear_change_s for r in plan.rigs)
    shift = after_s + gear_s
    new_rigs = []
    for rp in plan.rigs:
        try:
            extra = sub.rig(rp.id).legs
        except KeyError:
            extra = ()
        if not extra or not rp.legs:
            new_rigs.append(rp)
            continue
        last = rp.legs[-1]
        first = extra[0]
        assert isinstance(last, Move) and last.dest == PARK and isinstance(first, Move) and first.origin == START
        tail = first.path.copy()
        tail[:, T] += shift
        end = last.path[-1].copy()
        end[G] = tail[0, G]
        hold = end.copy()
        hold[T] = max(after_s, end[T])
        merged = np.vstack([last.path[:-1], end, hold, tail])
        legs = list(rp.legs[:-1]) + [Move(last.origin, first.dest, merged)] + [_shift(leg, shift) for leg in extra[1:]]
        new_rigs.append(RigPlan(rp.id, tuple(legs), rp.removed_at_s))
    ttc = max((r.t_end for r in new_rigs if r.removed_at_s is None), default=0.0)
    solver = dict(plan.solver)
    solver["replanned"] = list(solver.get("replanned", [])) + [dict(sub.solver)]
    return Plan(plan.instance, ttc, tuple(new_rigs), solver, plan.executed)


def splice_joint(plan: Plan, sub: Plan, takeovers: list[Takeover], after_s: float) -> Plan:
    """``plan`` with each takeover rig's legs after its takeover replaced by its legs in ``sub`` (a plan
    of :func:`joint_instance`), shifted by ``after_s`` (s, at least every kept leg's end); the first new
    move leaves the takeover hole (or the start pose)."""
    by_rig = {tk.rig: tk for tk in takeovers}
    new_rigs = []
    for rp in plan.rigs:
        tk = by_rig.get(rp.id)
        if tk is None:
            new_rigs.append(rp)
            continue
        extra = [_shift(leg, after_s) for leg in sub.rig(rp.id).legs]
        if extra:
            first = extra[0]
            assert isinstance(first, Move) and first.origin == START
            extra[0] = Move(tk.hole if tk.hole is not None else START, first.dest, first.path)
        new_rigs.append(RigPlan(rp.id, tuple(rp.legs[:tk.keep]) + tuple(extra), rp.removed_at_s))
    ttc = max((r.t_end for r in new_rigs if r.removed_at_s is None), default=0.0)
    solver = dict(plan.solver)
    solver["replanned"] = list(solver.get("replanned", [])) + [dict(sub.solver)]
    return Plan(plan.instance, ttc, tuple(new_rigs), solver, plan.executed)


def truncate(instance: Instance, plan: Plan, rig: str, last_hole: str, path: np.ndarray) -> Plan:
    """``plan`` with ``rig`` going to park straight after ``last_hole`` along ``path`` (times from 0 s)."""
    rp = plan.rig(rig)
    cut = next(i for i, leg in enumerate(rp.legs)
               if isinstance(leg, Activity) and leg.kind == "delevel" and leg.target == last_hole)
    p = np.array(path, float)
    p[:, T] += rp.legs[cut].t_end - p[0, T]
    legs = tuple(rp.legs[:cut + 1]) + (Move(last_hole, PARK, p),)
    rigs = tuple(RigPlan(r.id, legs, r.removed_at_s) if r.id == rig else r for r in plan.rigs)
    return Plan(plan.instance, max((r.t_end for r in rigs if r.removed_at_s is None), default=0.0), rigs,
                plan.solver, plan.executed)


def oracle_park_path(instance: Instance) -> ParkPath:
    """A :data:`ParkPath` asking the motion oracle (built on first use)."""
    holder: list = []

    def park_path(rig: str, hole: str, heading: float, piles: frozenset) -> np.ndarray | None:
        from ..motion.api import Endpoint
        from ..motion.oracle import Oracle
        if not holder:
            holder.append(Oracle(instance))
        k = instance.settings.grid_index(math.degrees(heading))
        if k is None:
            return None
        tr = holder[0].transition(rig, Endpoint.hole(hole, k), Endpoint.park(rig), frozenset(piles))
        return None if tr is None else tr.path
    return park_path


def _headings_near(oracle, instance: Instance, hole: str, heading: float | None) -> list[int]:
    """Grid headings of ``hole``, the one nearest ``heading`` (rad) first."""
    eps = oracle.hole_endpoints(hole)
    if heading is None:
        return [e.heading for e in eps]
    return [e.heading for e in sorted(eps, key=lambda e: abs(math.remainder(oracle.pose(e).heading - heading,
                                                                            2 * math.pi)))]


def _rig_schedule(instance: Instance, oracle, rig: str, holes: list[str], warm: WarmStart,
                  budget: int | None = None, fixed: int = 0, memo: dict | None = None):
    """``rig`` drills ``holes`` in order from its start, back to back from 0 s, each at the warm start's
    heading when the motions in and on allow it (else the nearest heading that does: a depth-first
    search over the headings, at most ``budget`` motion queries (default 400, or 20 per hole),
    remembering the endpoints from which the rest failed); None when no headings work.

    ``fixed``: the first ``fixed`` holes (the rig's own remaining work) are searched on their own first,
    and the search of the rest starts from where they end, never changing them (with ``memo``, a dict
    the caller keeps, that first part is searched once per rig)."""
    from ..motion.api import Endpoint
    from ..realise import RigSchedule, Visit
    if not all(instance.may_drill(rig, h) for h in holes):
        return None
    model = instance.model_of(rig)
    dwell = {h: model.level_s + instance.drill_time(h, model) + model.delevel_s for h in holes}
    order = {h: _headings_near(oracle, instance, h, warm.headings.get(h)) for h in holes}
    left = [budget if budget is not None else max(400, 20 * len(holes))]

    def ask(a, b, piles):
        left[0] -= 1
        return oracle.transition(rig, a, b, piles)

    dead: set[tuple[int, object]] = set()  # (i, endpoint) from which the rest cannot be done

    def dfs(i: int, here, t: float, stop: int) -> list | None:
        piles = frozenset(holes[:i])
        if i == stop:
            if stop < len(holes):
                return [(here, t)]
            tr = ask(here, Endpoint.park(rig), piles)
            return None if tr is None else [(None, t, tr)]
        for k in order[holes[i]]:
            dest = Endpoint.hole(holes[i], k)
            if (i + 1, dest) in dead:
                continue
            if left[0] <= 0:
                return None
            tr = ask(here, dest, piles)
            if tr is None:
                continue
            rest = dfs(i + 1, dest, t + tr.duration_s + dwell[holes[i]], stop)
            if rest is not None:
                return [(k, t, tr)] + rest
            if left[0] > 0:
                dead.add((i + 1, dest))
        return None

    fixed = min(fixed, len(holes))
    if 0 < fixed < len(holes):
        key = (rig, tuple(holes[:fixed]))
        memo = {} if memo is None else memo
        if key not in memo:
            memo[key] = dfs(0, Endpoint.start(rig), 0.0, fixed)
        head = memo[key]
        if head is None:
            return None
        here, t = head[-1]
        rest = dfs(fixed, here, t, len(holes))
        steps = None if rest is None else head[:-1] + rest
    else:
        steps = dfs(0, Endpoint.start(rig), 0.0, len(holes))
    if steps is None:
        return None
    visits = tuple(Visit(h, k, t, t + tr.duration_s, transition=tr) for h, (k, t, tr) in zip(holes, steps))
    _, t_park, tr_park = steps[-1]
    return RigSchedule(rig, visits, t_park, park_transition=tr_park)


def warm_start(instance: Instance, oracle, warm: WarmStart, verify_plan: Callable | None = None,
               time_limit: float = 20.0):
    """The shortest verified realisation (:class:`dp3_cp.realise.Realised`) of the current plan's order
    and headings on ``instance`` (a :func:`sub_instance` or :func:`joint_instance`): each rig drills its
    :attr:`WarmStart.base` holes, then the orphans go to one rig, forwards or backwards, or for two or
    more rigs the order is cut in two between each pair (in the middle and where the two rigs' hole
    counts even out, each part either way), or one rig takes every orphan and hands the last of its
    own holes to another, one more at a time up to even hole counts while that rig can take them
    (tried after the orphans in the plan's order for one rig). Each rig's own work is searched once and kept. No new variant is tried after ``time_limit`` s once one verified. None when none
    verifies."""
    from ..realise import realise
    from ..verify import verify as verify_default
    check = verify_plan or verify_default
    ids = {t.id for t in instance.targets}
    holes = [h for h in warm.holes if h in ids]
    rigs = [r.id for r in instance.rigs]
    base = {r: [h for h in warm.base.get(r, ()) if h in ids and h not in holes] for r in rigs}
    # a variant: per rig, the holes it keeps of its own work and the holes it drills after them
    m = len(holes)
    stuck: set[tuple[str, str]] = set()  # (a, b): b could not take the last j of a's holes

    def variants():
        for r in rigs:
            yield None, {r: (base[r], holes)}
        for a in rigs:
            for b in rigs:
                # a takes every orphan and hands the end of its own work to b, one more hole at a time
                # up to even hole counts, while b can take them (b may not reach the orphans at all)
                n = len(base[a])
                for j in range(1, min(n - 1, round((n + m - len(base[b])) / 2)) + 1):
                    if a == b or (a, b) in stuck:
                        break
                    yield (a, b), {a: (base[a][:n - j], holes), b: (base[b], base[a][n - j:])}
        for r in rigs:
            yield None, {r: (base[r], holes[::-1])}
        for a in rigs:
            for b in rigs:
                if a == b or m < 2:
                    continue
                # the halves, and the cut that evens out the two rigs' hole counts; each part either way
                even = min(m - 1, max(1, round((len(base[b]) + m - len(base[a])) / 2)))
                for cut in sorted({m // 2, even}):
                    for head in (holes[:cut], holes[:cut][::-1]):
                        for tail in (holes[cut:][::-1], holes[cut:]):
                            yield None, {a: (base[a], head), b: (base[b], tail)}
    memo: dict[tuple, object] = {}
    heads: dict = {}

    def schedule(r: str, own: list[str], extra: list[str]):
        key = (r, tuple(own), tuple(extra))
        if key not in memo:
            memo[key] = _rig_schedule(instance, oracle, r, own + extra, warm, fixed=len(own), memo=heads)
        return memo[key]

    best = None
    deadline = time.monotonic() + time_limit
    for pair, var in variants():
        if best is not None and time.monotonic() > deadline:
            break
        lists = {r: var.get(r, (base[r], [])) for r in rigs}
        if pair is not None and schedule(pair[1], *lists[pair[1]]) is None:
            stuck.add(pair)  # the receiving rig cannot drive its share: it cannot take more either
            continue
        scheds = [schedule(r, own, extra) for r, (own, extra) in lists.items() if own or extra]
        if any(s is None for s in scheds):
            continue
        rz = realise(instance, oracle, scheds, solver={"name": "warm start", "status": "FEASIBLE"})
        if not rz.ok or (best is not None and rz.plan.ttc_s >= best.plan.ttc_s):
            continue
        if not check(instance, rz.plan):
            best = rz
    return best


def _oracle_for(inst: Instance, cache_dir):
    from ..motion.oracle import Oracle
    oracle = Oracle(inst, cache_dir=cache_dir)
    for r in inst.rigs:  # the motion tables first: not counted against the planning time
        oracle.table(r.id)
    return oracle


def search_planner(time_limit: float = 20.0, seed: int = 0, cache_dir=None) -> Planner:
    """A :data:`Planner` running the paper's heuristic search, :func:`dp3_cp.search.solve.solve_search`;
    the warm start's plan when the search finds none (or a longer one)."""
    def plan_it(inst: Instance, warm: WarmStart | None = None) -> Plan | None:
        from ..search.solve import solve_search
        oracle = _oracle_for(inst, cache_dir)
        rz = warm_start(inst, oracle, warm) if warm is not None else None
        plan = solve_search(inst, time_limit=time_limit, seed=seed, oracle=oracle).plan
        if plan is None or (rz is not None and rz.plan.ttc_s < plan.ttc_s):
            return rz.plan if rz is not None else None
        return plan
    return plan_it


def cp_planner(time_limit: float = 20.0, seed: int = 0, cache_dir=None, log: Callable[[str], None] | None = None
               ) -> Planner:
    """A :data:`Planner` running :func:`dp3_cp.cp.solve_cp` (imported on first use) for ``time_limit`` s
    after the motion tables, from the warm start's plan; once more with twice the time when it ends
    without a plan."""
    def plan_it(inst: Instance, warm: WarmStart | None = None) -> Plan | None:
        from ..cp.solve import solve_cp
        from ..result import NO_PLAN
        oracle = _oracle_for(inst, cache_dir)
        rz = warm_start(inst, oracle, warm) if warm is not None else None
        if log:
            log(f"warm start: {'TTC %.1f s' % rz.plan.ttc_s if rz is not None else 'no verified plan'}")
        limit = time_limit
        for _ in range(2):
            res = solve_cp(inst, time_limit=limit, workers=1, seed=seed, oracle=oracle, initial=rz, log=log)
            if res.plan is not None or res.status != NO_PLAN:
                break
            limit *= 2
        if res.plan is None and rz is not None:  # e.g. INFEASIBLE read off the pruned tables
            return rz.plan
        return res.plan
    return plan_it
