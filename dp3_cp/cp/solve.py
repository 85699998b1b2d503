"""``solve_cp``: the CP-SAT planner end to end.

instance -> motion oracle (transition tables) -> :class:`~.arcs.Arcs` and
:class:`~.space.Space` -> pre-checks (reasons a bench cannot be solved) ->
lower bound (:mod:`.bounds`) -> constructive hint (:mod:`.construct`) -> lazy
loop (:mod:`.lazy`) -> :class:`~dp3_cp.result.Result` with the best plan the
verifier accepted.
"""
from __future__ import annotations

import time
from typing import Callable

from ..check import check_instance
from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle
from ..result import FEASIBLE, INFEASIBLE, NO_PLAN, OPTIMAL, Result
from ..verify import verify as verify_plan
from .arcs import Arcs, build_arcs, prune_options
from .bounds import lower_bound
from .construct import add_block_legs, assign_blocks, row_sweep_hint, sweep_order, zones
from .lazy import run_lazy
from .serpentine import candidates, serpentines, timed_construction
from ..realise import Realised, realise
from .space import Space, build_space
from .timing import time_routes

SOLVER_NAME = "cp-sat"
MAX_OPTIONS = 60_000  #: hole-to-hole options kept in the model (the fastest per arc and origin heading)
SERPENTINE_SHARE = 0.4  #: share of the time left after the tables that the constructive candidates may take
CONSTRUCTION_S = 8.0  #: at most this long (s) re-timing one construction with CP-SAT
_LATER = ("routes pinned", "assignment pinned", "full")  #: the lazy stages after a re-timed construction
ZONE_HOLES = 150  #: benches with more holes are decomposed into overlapping rig zones (row sweep)
TIMED_SHARE = 0.75  #: share of the time limit that large benches' timed constructions may take


def _verdict(problems) -> str:
    """For the log: "verified", or how many problems a plan has and the first one."""
    return "verified" if not problems else f"{len(problems)} problems ({str(problems[0])[:120]})"


CONFIRM_NEIGHBOURS = 3  #: nearest holes asked (every heading pair) before a hole is declared unreachable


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
    from .model import _same_pose

    reasons: list[str] = []
    for t in instance.targets:
        if not arcs.headings[t.id]:
            reasons.append(f"{t.id}: no allowed heading on the grid")
            continue
        rigs = [r.id for r in instance.rigs if instance.may_drill(r.id, t.id)]
        into = any(arcs.start[r].get(t.id) for r in rigs) or any(
            j == t.id and opts for g in arcs.hole.values() for (i, j), opts in g.items())
        out = any(arcs.park[r].get(t.id) for r in rigs) or any(
            i == t.id and opts for g in arcs.hole.values() for (i, j), opts in g.items())
        if not into and (oracle is None or not _confirm(instance, oracle, arcs, t.id, onto=True)):
            reasons.append(f"{t.id}: the motion oracle found no motion onto the hole (any rig, any heading)")
        if not out and (oracle is None or not _confirm(instance, oracle, arcs, t.id, onto=False)):
            reasons.append(f"{t.id}: the motion oracle found no motion away from the hole (any rig, any heading)")
    for rig in instance.rigs:
        if not any(arcs.park[rig.id].values()) and arcs.direct[rig.id] is None \
                and not _same_pose(rig.start, rig.park) and not _park_confirmed(instance, oracle, arcs, rig.id):
            reasons.append(f"rig {rig.id}: the motion oracle found no motion to its park pose")
        hit = space.pose_piles.get((rig.id, "park"), frozenset())
        if hit:
            reasons.append(f"rig {rig.id}: its park footprint touches the pile of {', '.join(sorted(hit))}")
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


def _checked(instance: Instance, oracle: MotionOracle, schedules, verify: Callable) -> tuple[Realised, list]:
    """A construction's schedules realised into a plan (paths from the oracle) and what is wrong
    with it: the realisation's failures, else the verifier's problems (empty: a verified plan)."""
    rz = realise(instance, oracle, schedules, solver={"name": SOLVER_NAME, "status": FEASIBLE})
    return rz, rz.failures or verify(instance, rz.plan)


def _precedence_timed(instance: Instance, oracle: MotionOracle, arcs: Arcs, space: Space, snake, verify: Callable,
                      log, t0: float):
    """A construction's routes timed by precedences (:func:`.timing.time_routes`), realised and
    verified: the plan, or None (the legs and the pile rule alone close a cycle, the greedy pass
    found no times, or the realised plan fails the verifier; CP-SAT's re-timing is left to try)."""
    tm = time_routes(instance, oracle, arcs, space, snake.routes())
    if tm.schedules is None:
        if log:
            log(f"serpentine: {'no times exist' if tm.fixed_cycle else 'no precedence times'} for these routes "
                f"({'; '.join(tm.cycle[:2])})")
        return None
    rz, problems = _checked(instance, oracle, tm.schedules, verify)
    if log:
        log(f"serpentine timed by precedences: TTC {rz.plan.ttc_s:.1f} s, "
            + _verdict(problems)
            + f" ({time.monotonic() - t0:.1f} s)")
    return rz if not problems else None


def _timed_first(instance: Instance, oracle: MotionOracle, arcs: Arcs, space: Space, verify: Callable,
                 deadline: float, log, t0: float, target_s: float | None = None
                 ) -> tuple[Realised, dict[str, int], float] | None:
    """The shortest verified plan of a large bench among the serpentine candidates
    (:func:`.serpentine.candidates`) routed and timed without CP-SAT
    (:func:`.serpentine.timed_construction`) by ``deadline``, realised and verified; with its
    CP-SAT hint and when it was found (s from ``t0``). Stops at the first plan no longer than
    ``target_s`` (s)."""
    best = None
    for cand in candidates(instance):
        if time.monotonic() > deadline or (best is not None and target_s is not None
                                           and best[0].plan.ttc_s <= target_s + 1e-6):
            break
        got = timed_construction(instance, oracle, arcs, space, cand, deadline=deadline, log=log)
        if got is None:
            continue
        snake, tm = got
        rz, problems = _checked(instance, oracle, tm.schedules, verify)
        if log:
            log(f"timed construction: TTC {rz.plan.ttc_s:.1f} s (no-wait {tm.nowait_ttc_s:.1f} s, {tm.pairs} "
                f"meeting pairs), " + _verdict(problems)
                + f" ({time.monotonic() - t0:.1f} s)")
        if not problems and (best is None or rz.plan.ttc_s < best[0].plan.ttc_s):
            best = rz, snake.hint(instance, arcs), time.monotonic() - t0
    return best


def solve_cp(instance: Instance, time_limit: float = 60.0, workers: int = 2, seed: int = 0,
             log: Callable[[str], None] | None = None, oracle: MotionOracle | None = None,
             verify: Callable | None = None, initial: Realised | None = None,
             target_ttc_s: float | None = None) -> Result:
    """Plan ``instance`` with CP-SAT and the lazy motion loop within ``time_limit`` seconds.

    Returns a :class:`Result`: status OPTIMAL (the verified plan meets the lower bound, or is
    optimal for the model and its bound closes), FEASIBLE (a verified plan), INFEASIBLE (with the
    reasons in ``diagnosis``) or NO_PLAN. The plan, when there is one, passed ``verify``;
    ``lower_bound_s`` is the assignment-relaxation bound of :mod:`.bounds`, a bound on every plan.
    ``initial``: a verified plan to start from (e.g. the re-planned work of a run under execution,
    :func:`dp3_cp.execute.replan.warm_start`), kept as the best plan until the loop beats it.
    ``target_ttc_s``: stop as soon as a verified plan with a TTC of at most this (s) is found
    (``math.inf``: the first verified plan).
    """
    t0 = time.monotonic()
    verify = verify or verify_plan
    problems = check_instance(instance)
    if problems:
        return Result(SOLVER_NAME, INFEASIBLE, None, None, None, time.monotonic() - t0,
                      diagnosis=[str(p) for p in problems])
    if oracle is None:
        from ..motion.oracle import Oracle
        oracle = Oracle(instance)
    arcs = build_arcs(instance, oracle)
    space = build_space(instance, oracle, arcs)
    t_tables = time.monotonic() - t0
    if log:
        log(f"tables: {arcs.count()} options in {t_tables:.1f} s")
    reasons = diagnose(instance, arcs, space, oracle)
    if reasons:
        return Result(SOLVER_NAME, INFEASIBLE, None, None, None, time.monotonic() - t0, diagnosis=reasons)
    pruned = prune_options(arcs, MAX_OPTIONS)
    zone_map = zones(instance) if len(instance.targets) > ZONE_HOLES else None
    if log and (pruned or zone_map):
        log(f"model size: {'kept the ' + str(pruned) + ' fastest options per arc and heading; ' if pruned else ''}"
            f"{'rig zones from the row sweep' if zone_map else ''}")
    hint, warm, initial, first_s = None, initial, None, None
    known_cuts: list = []  # cuts from the constructions' geometry, valid for every later model
    timed_done = False
    t_snake = time.monotonic() + SERPENTINE_SHARE * (time_limit - (time.monotonic() - t0))
    if zone_map is not None:  # large benches: constructions timed by precedences (no CP-SAT)
        got = _timed_first(instance, oracle, arcs, space, verify, t0 + TIMED_SHARE * time_limit, log, t0,
                           target_ttc_s)
        if got is not None:
            initial, hint, first_s = got
    def retime(snake):
        # coordination only: CP-SAT re-times the construction with every pair of its items that
        # meet in space kept apart in time (the lazy loop's "construction" stage alone)
        nonlocal known_cuts
        timed = run_lazy(instance, oracle, arcs, space, lower_bound_s=None,
                         time_limit=max(0.5, min(CONSTRUCTION_S, t_snake - time.monotonic())),
                         workers=workers, seed=seed, verify=verify, log=log, hint=snake.hint(instance, arcs),
                         t0=t0, solver_name=SOLVER_NAME, only=("construction",), cuts=known_cuts)
        known_cuts = timed.cuts
        return timed if timed.best is not None else None

    for snake in serpentines(instance, oracle, arcs, deadline=t_snake) if initial is None else ():
        rz, problems = _checked(instance, oracle, snake.schedules(instance), verify)
        if hint is None or not problems:
            hint = snake.hint(instance, arcs)
        if log:
            log(f"serpentine: TTC {rz.plan.ttc_s:.1f} s, "
                + _verdict(problems)
                + f" ({time.monotonic() - t0:.1f} s)")
        if not problems:
            initial, first_s = rz, time.monotonic() - t0
            break
        if rz.ok and all(getattr(v, "rule", "") == "rig-overlap" for v in problems):
            # coordination only: timed by precedences at once (a plan in a fraction of a second),
            # then by CP-SAT, whose times may be shorter and from which the later stages start
            got = _precedence_timed(instance, oracle, arcs, space, snake, verify, log, t0)
            if got is not None:
                initial, first_s, hint = got, time.monotonic() - t0, snake.hint(instance, arcs)
                if target_ttc_s is not None and got.plan.ttc_s <= target_ttc_s + 1e-6:
                    break  # short enough for the caller: no re-timing
            timed = retime(snake)
            if timed is not None:
                hint, timed_done = timed.best_values, True
                if initial is None or timed.best.plan.ttc_s < initial.plan.ttc_s:
                    initial, first_s = timed.best, timed.time_to_first_s if got is None else first_s
            if initial is not None:
                break
        if time.monotonic() > t_snake:
            break
    if warm is not None and (initial is None or warm.plan.ttc_s < initial.plan.ttc_s):
        initial, first_s = warm, 0.0
    if hint is None and log:
        log("serpentine: no complete construction; row sweep hint")
    if hint is None:
        blocks = assign_blocks(instance, sweep_order(instance))
        legs = add_block_legs(instance, oracle, arcs, blocks) if time.monotonic() - t0 < 0.5 * time_limit else 0
        if log and legs:
            log(f"constructive sweep: {legs} start/park options added for the rigs' blocks")
        hint = row_sweep_hint(instance, arcs, blocks)
    # the bound after the construction: the first plan does not need it
    bound = lower_bound(instance, time_limit=min(5.0, max(0.5, 0.08 * time_limit)), workers=max(1, workers), seed=seed)
    if bound.infeasible:
        return Result(SOLVER_NAME, INFEASIBLE, None, None, None, time.monotonic() - t0,
                      diagnosis=["no assignment of holes to rigs respects the forbid rules"])
    if log:
        log(f"lower bound {bound.ttc_s:.1f} s ({bound.relaxation})")
    remaining = time_limit - (time.monotonic() - t0)
    # with no construction re-timed by CP-SAT the lazy stages start from the first one's routes without
    # the constructions' route cuts (conservative: whole stands, sweep hulls; they can exclude every
    # schedule of these routes that the realised plans' own conflicts would allow)
    out = run_lazy(instance, oracle, arcs, space, lower_bound_s=bound.ttc_s, time_limit=max(0.1, remaining),
                   workers=workers, seed=seed, verify=verify, log=log, hint=hint, t0=t0,
                   solver_name=SOLVER_NAME, zones=zone_map, initial=initial, initial_s=first_s,
                   cuts=known_cuts if timed_done else None, only=_LATER, target_s=target_ttc_s)
    wall = time.monotonic() - t0
    stats = {"iterations": [vars(i) for i in out.iterations], "cuts": len(out.cuts),
             "pruned_to": pruned, "zones": zone_map is not None,
             "options": out.stats.get("options"), "tables_s": t_tables,
             "relaxation": bound.relaxation, "model_optimal": out.model_optimal}
    if out.best is None:
        reasons = diagnose(instance, arcs, space, oracle) if out.infeasible else []
        if reasons:
            return Result(SOLVER_NAME, INFEASIBLE, None, None, bound.ttc_s, wall,
                          iterations=len(out.iterations), diagnosis=reasons, stats=stats)
        # an infeasible model is no proof: its motions come from pruned tables
        note = ["the CP-SAT model is infeasible with the motions the oracle's tables hold (no allocation, "
                "order and headings satisfy the pile, coordination and rule constraints); single queries "
                "confirmed every hole and park pose reachable"] if out.infeasible else []
        return Result(SOLVER_NAME, NO_PLAN, None, None, bound.ttc_s, wall, iterations=len(out.iterations),
                      diagnosis=note, stats=stats)
    ttc = out.best_ttc_s
    status = OPTIMAL if ttc <= bound.ttc_s + 1e-6 else FEASIBLE
    plan = out.best.plan
    solver_info = dict(plan.solver)
    solver_info.update({"name": SOLVER_NAME, "status": status, "wall_s": round(wall, 3),
                        "lower_bound_s": bound.ttc_s, "iterations": len(out.iterations),
                        "cuts": len(out.cuts)})
    from dataclasses import replace
    plan = replace(plan, solver=solver_info)
    return Result(SOLVER_NAME, status, plan, ttc, bound.ttc_s, wall, iterations=len(out.iterations),
                  time_to_first_s=out.time_to_first_s, history=out.history, stats=stats)
