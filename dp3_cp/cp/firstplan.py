"""The first verified plan: routing (:mod:`.route`) and coordination (:mod:`.coordinate`) in a
lazy loop, the serpentine constructions as extra warm starts.

First every rig's route built backwards from the park poses (:mod:`.backward`: no motion over
a pile that exists when it is driven, on any bench shape) from the tables, coordinated; then the
serpentine constructions of a bench with rows, as they are or timed by precedences (at most
``QUICK_S`` + ``QUICK_PER_HOLE_S`` per hole; when every one was tried and none was complete, the
serpentines are not tried again later), the better plan kept; with no plan yet, the routes built
backwards again, asking the oracle and keeping the rigs apart (``VARIANTS``). Their routes are the
routing's warm start when none verifies; when one does, the routing below still runs for
``PLAN_ROUTING_SHARE`` of the time left and its first verified plan, when better, is kept (the
constructions win on different benches). Then solve, check, add, re-solve, each round's
allocation also ordered backwards (the construction keeping each hole with the rig the routing
gave it to where it can): the routing's routes go to the coordination; when a
rig's heading search finds no motion along its route (the oracle has none for
a hole pair the routing estimated, or none around the rig's own piles), that
hole pair is forbidden to the routing; when the routes and piles block each
other (a cycle the coordination cannot break), each blocking hole is given to
the rig whose motion crosses it; then the routing is solved again from the
routes it had. When the greedy times of the coordination do not verify, CP-SAT
re-times the same routes (:mod:`.improve`'s ``times`` step). On a bench of at most
``SERPENTINE_HOLES`` holes with no plan after the quick serpentines, the large benches' row runs
and blocks are timed in a quick turn of their own (:func:`_row_runs`: on long rows of small rigs
the serpentines' turns at the tight end sweep over the neighbours' rows); their plan is held
aside (``Incumbent.show``: the user has it at once, in the progress and the history) and taken
only when the routing's first share of the time passed with no plan, or at the end when no stage
found a better one, because a row run is a poor plan on benches of other shapes and a plan in
hand cuts the routing's rounds short. With a ``target_s`` (the caller's ``target_ttc_s``; ``--first``: infinite),
the first verified plan of at most that TTC ends the search at once, wherever it comes from (a
plan held aside included). What is left when time runs out is returned as a diagnosis naming the
rigs and holes.

Units: seconds.
"""
from __future__ import annotations

import math
import time
from typing import Callable

from ..instance import Instance
from ..motion.api import MotionOracle
from .arcs import Arcs
from .backward import Backward, backward_routes
from .coordinate import Construction, coordinate
from .headings import Steps, prefer_routed
from .improve import Incumbent, realise_checked
from .route import Router
from .serpentine import candidates, serpentines, timed_construction
from .construct import assign_blocks, row_sweep_hint, sweep_order
from .lazy import run_lazy
from .reorder import exit_blockers
from .timing import Timed, time_routes
from .space import Space

ROUNDS = 30  #: routing rounds at most before giving up on a first plan
FAST_ROUNDS = 12  #: ... of which the first ones route along the tables' motions only (no oracle queries)
ROUTE_SHARE = 0.15  #: share of the time left that the first routing may take
COORDINATE_SHARE = 0.15  #: ... and one coordination of a routing's routes
ROUTING_SHARE = 0.3  #: share of the time left after the tables for the first routing rounds (then the
#: serpentines with ``SERPENTINE_SHARE`` of what is left, then routing rounds again)
PLAN_ROUTING_SHARE = 0.5  #: ... and for the whole routing loop once the routes built backwards gave a plan
SERPENTINE_SHARE = 0.65
QUICK_SHARE = 0.4  #: share of the time the serpentines may take first, realised or timed by precedences
QUICK_S, QUICK_PER_HOLE_S = 4.0, 0.1  #: ... and at most this long (s, and s per hole): the routing's turn
SERPENTINE_HOLES = 150  #: larger benches try the reverse-out serpentines (timed by precedences) only
RUN_S, RUN_PER_HOLE_S = 3.0, 0.03  #: ... each for at most this long (s, and s per hole) before the next
#: ones have a turn (p600: 6-7 s for one that verifies, c42 with 292 holes 7.3 s)
BACKWARD_SHARE = 0.3  #: share of the time left that the routes built backwards may take, timed
FIRST_S, FIRST_PER_HOLE_S = 1.0, 0.06  #: ... and at most this long (s, and s per hole) the first time
#: the routes built backwards tried in turn (the first before the serpentines, the others after them when
#: no plan was found): (oracle queries per hole, cost of a hole near another rig's, s)
VARIANTS = ((0.25, 120.0), (1.0, 120.0), (0.25, 600.0), (1.0, 600.0))
SWAPS = 4  #: first holes swapped between two rigs whose items no order fits, at most


def first_plan(instance: Instance, oracle: MotionOracle, arcs: Arcs, space: Space, router: Router,
               inc: Incumbent, verify: Callable, deadline: float, *, seed: int = 0,
               target_s: float | None = None) -> list[str]:
    """Find a first verified plan into ``inc``; returns what blocked it (empty when found)."""
    log = inc.log
    steps = Steps(arcs, oracle, reuse=True)
    size = len(instance.settings.heading_grid_deg())
    stuck: list[str] = []

    def meets(best) -> bool:  # a verified plan within the caller's target: stop here
        return target_s is not None and best is not None and best.plan.ttc_s <= target_s + 1e-6

    def met() -> bool:
        return meets(inc.best)

    initial = _backward(instance, oracle, arcs, space, steps, inc, verify, VARIANTS[:1], time.monotonic() + min(
        BACKWARD_SHARE * (deadline - time.monotonic()), FIRST_S + FIRST_PER_HOLE_S * len(instance.targets)))
    if met():
        return []
    t_quick, before = time.monotonic(), inc.best
    tried: dict[int, bool] = {}  # the large benches' row runs timed so far (a later turn goes on after them)
    again = _serpentines(instance, oracle, arcs, space, inc, verify, _quick_end(instance, deadline), quick=True,
                         tried=tried)
    if log:
        log(f"{time.monotonic() - inc.t0:6.1f} s  serpentines ({time.monotonic() - t_quick:.1f} s): "
            + ("a better verified plan" if inc.best is not before else "none better verified")
            + ("" if again or inc.best is not None else ", and no complete construction: not tried again"))
    if inc.best is not before:
        return []
    if inc.best is None and len(instance.targets) <= SERPENTINE_HOLES:  # (larger: in the quick turn)
        _row_runs(instance, oracle, arcs, space, inc, verify, deadline)  # a plan held aside (inc.shown)
        if meets(inc.shown):
            inc.take_shown()
            return []
    if inc.best is None:
        initial = _backward(instance, oracle, arcs, space, steps, inc, verify, VARIANTS[1:],
                            time.monotonic() + BACKWARD_SHARE * (deadline - time.monotonic())) or initial
    if met():
        return []
    have_plan = inc.best is not None  # then the routing's first plan, if it comes soon, is a second start
    if have_plan:
        initial = None
    share = PLAN_ROUTING_SHARE if have_plan else ROUTING_SHARE
    phase_end = time.monotonic() + share * (deadline - time.monotonic())
    warm_done = not again or have_plan
    for rnd in range(ROUNDS):
        if not have_plan and rnd and time.monotonic() > phase_end:  # the routing's share passed with no plan
            have_plan = inc.take_shown()
        left = deadline - time.monotonic()
        if left < 1.0 or (have_plan and time.monotonic() > phase_end):
            break
        if not warm_done and rnd and time.monotonic() > phase_end:  # the serpentines, then routing again
            warm_done = True
            _cp_turn(instance, oracle, arcs, space, inc, verify,
                     time.monotonic() + SERPENTINE_SHARE * (deadline - time.monotonic()), tried=tried)
            if inc.best is not None:
                return []
        budget = max(1.0, min(ROUTE_SHARE * left, 1.5 + len(instance.targets) / 40)) if rnd == 0 else \
            max(0.5, min(0.05 * left, 2.0))
        routes = router.solve(budget, initial=initial, seed=seed + rnd)
        inc.iterations += 1
        if routes is None:
            stuck = ["the routing found no allocation of the holes to the rigs with the motions known "
                     "(forbid and drill-last rules, holes no rig reaches)"]
            if not router.relax():
                break
            if log:
                log("routing: no allocation with the repairs so far; they are forgotten, routing afresh")
            initial = None
            continue
        if log:
            log(f"{time.monotonic() - inc.t0:6.1f} s  routing round {rnd + 1}: makespan estimate "
                f"{routes.makespan_s:.0f} s, {len(routes.far)} hole pairs beyond the motion tables")
        seqs = routes.sequences()
        until = min(deadline - 0.5, time.monotonic() + max(5.0, COORDINATE_SHARE * left))
        if have_plan or inc.shown is not None:  # a plan in hand, or held aside
            until = min(until, max(phase_end, time.monotonic() + 1.0))
        before = inc.best  # the routing's allocation ordered backwards, then its own order
        _backward(instance, oracle, arcs, space, steps, inc, verify, VARIANTS[:1], until,
                  owner={h: r for r, seq in seqs.items() for h in seq})
        guided = inc.best is not before
        if guided and met():
            return []
        prefer = {r: prefer_routed(routes.headings(), size) for r in seqs}
        steps.failed = None
        asks = 0.0 if rnd < FAST_ROUNDS else 0.5 + 0.25 * (rnd - FAST_ROUNDS)
        out = coordinate(instance, oracle, arcs, space, seqs, prefer, deadline=until, steps=steps,
                         asks=asks, dp=True, log=log)
        initial = seqs
        if guided and not have_plan:  # a plan: the routing goes on for its share of the time only
            have_plan = True
            phase_end = time.monotonic() + PLAN_ROUTING_SHARE * (deadline - time.monotonic())
        if isinstance(out, tuple):
            built, tm = out
            rz, problems = realise_checked(instance, oracle, tm.schedules, verify)
            if not problems:
                inc.offer(rz, "routing", built)
                return []
            if log:
                log(f"routes timed, but the plan has {len(problems)} problems ({problems[0]}); CP-SAT re-times them")
            if _retimed(instance, oracle, arcs, space, inc, verify, built, deadline):
                return []
            stuck = [f"the routes could be timed but not verified: {problems[0]}"]
            continue
        if out is None:
            if steps.failed is None:  # the coordination ran out of its share of the time
                stuck = ["the coordination of the routes did not finish in its share of the time"]
                initial = None
                continue
            # every rig with no chain of motions along its route, each told to the routing
            stuck = [_no_motion(arcs, router, r, seqs.get(r, []), steps.deepest.get(r, 0))
                     for r in sorted(steps.stuck or {steps.failed: []})]
            if log:
                log(f"coordination: {'; '.join(stuck)}; routing again")
            continue
        blocking = out.blocking or out.backward
        owner = {h: r for r, seq in seqs.items() for h in seq}
        moved = []
        for rig, hole in blocking[:3]:
            if hole in owner and owner[hole] != rig and instance.may_drill(rig, hole) and router.ban(owner[hole], hole):
                moved.append(f"{hole} to {rig}")
        if not moved and len(out.conflict) == 2:  # two items no order fits: one rig takes both holes
            pair = out.conflict if rnd % 2 == 0 else out.conflict[::-1]
            for (ra, ha), (rb, _) in (pair, pair[::-1]):  # the preferred way first, else the other
                if ha and ra != rb and instance.may_drill(rb, ha) and router.ban(ra, ha):
                    moved.append(f"{ha} to {rb}")
                elif not ha and seqs.get(ra):  # a start or park stand or a park leg: that rig ends elsewhere
                    router.forbid_leg(ra, seqs[ra][-1], park=True)
                    moved.append(f"{ra} to park from another hole than {seqs[ra][-1]}")
                if moved:
                    break
        stuck = [f"rigs block each other: {'; '.join(out.cycle[:3])}"]
        if log:
            log(f"coordination: {stuck[0]}; " + (f"giving {', '.join(moved)}" if moved else "routing again"))
        if not moved:
            initial = None  # start the routing afresh
    have_plan = inc.take_shown() or have_plan
    if met():
        return []
    if not warm_done or (again and have_plan and len(instance.targets) <= SERPENTINE_HOLES):
        # with a plan: every serpentine, re-timed by CP-SAT where it must be, and the lazy loop, the best kept
        _cp_turn(instance, oracle, arcs, space, inc, verify, deadline if inc.best is None else
                 time.monotonic() + SERPENTINE_SHARE * (deadline - time.monotonic()), every=inc.best is not None,
                 tried=tried)
    return [] if inc.best is not None else stuck


def _no_motion(arcs: Arcs, router: Router, r: str, seq: list[str], p: int) -> str:
    """Tell the routing that rig ``r`` found no motion at position ``p`` of its route ``seq`` (from
    hole p-1 to hole p; 0: the start leg; the route's length: the park leg): the hole pair or leg is
    forbidden, or, when the piles of holes drilled before close every way out of hole p-1, those
    holes are routed after it. What was found, as a sentence."""
    if 0 < p < len(seq):
        first = [x for x in exit_blockers(arcs, r, seq[p - 1], frozenset(seq[:p - 1]))
                 if router.precede(seq[p - 1], x)]
        if not first:
            router.forbid(arcs.group_of[r], seq[p - 1], seq[p])
        return (f"rig {r}: no motion from hole {seq[p - 1]} to hole {seq[p]} around its own piles"
                + (f" (every way out of {seq[p - 1]} crosses the piles of {', '.join(first)}: "
                   f"{seq[p - 1]} is drilled first)" if first else ""))
    if p == 0 and seq:
        router.forbid_leg(r, seq[0], park=False)
        return f"rig {r}: no motion from its start pose to hole {seq[0]}"
    if seq:
        router.forbid_leg(r, seq[-1], park=True)
    return f"rig {r}: no motion to its park pose from hole {seq[-1] if seq else '-'} around the piles"


def _backward(instance: Instance, oracle: MotionOracle, arcs: Arcs, space: Space, steps: Steps,
              inc: Incumbent, verify: Callable, variants, deadline: float,
              owner: dict[str, str] | None = None) -> dict[str, list[str]] | None:
    """Every rig's route built backwards from the park poses (:mod:`.backward`; ``owner``: an
    allocation it keeps to where it can), coordinated and verified into ``inc``: each of
    ``variants`` (of ``VARIANTS``) in turn while the time lasts, until one verifies. The first
    routes, as a warm start for the routing (None: no time)."""
    log = inc.log
    first = None
    for asks, near_s in variants:
        if time.monotonic() > deadline - 1.0:
            break
        t0 = time.monotonic()
        built = backward_routes(instance, steps, asks=int(asks * len(instance.targets)), near_s=near_s,
                                owner=owner, deadline=deadline)
        first = first or {r: list(seq) for r, seq in built.routes.items()}
        if log:
            log(f"{t0 - inc.t0:6.1f} s  routes built backwards{' on the routing allocation' if owner else ''}, "
                f"{asks:g} oracle queries per hole, {near_s:g} s near another rig ({time.monotonic() - t0:.1f} s)"
                + (f", {len(built.forced)} taken over piles" if built.forced else "")
                + (f", {len(built.rest)} holes no rig could take: {', '.join(built.rest[:6])}" if built.rest else ""))
        if _coordinated(instance, oracle, arcs, space, steps, inc, verify, built, deadline):
            break
    return first


def _coordinated(instance: Instance, oracle: MotionOracle, arcs: Arcs, space: Space, steps: Steps,
                 inc: Incumbent, verify: Callable, built: Backward, deadline: float) -> bool:
    """Routes built backwards coordinated (heading DP, timing) and, when verified, offered to ``inc``
    (whether that happened). When two rigs' items fit in no order (their first holes beside each
    other's start legs, say), the two holes are swapped between them and the routes timed again (at
    most ``SWAPS`` times); timed routes that do not verify are re-timed by CP-SAT."""
    log = inc.log
    routes = {r: list(seq) for r, seq in built.routes.items()}
    prefer = {r: prefer_routed(built.heading, len(instance.settings.heading_grid_deg())) for r in routes}
    for _ in range(SWAPS + 1):
        if time.monotonic() > deadline - 0.5:
            return False
        cand = {r: list(seq) for r, seq in routes.items()}
        steps.failed = None
        out = coordinate(instance, oracle, arcs, space, cand, prefer, deadline=deadline, steps=steps,
                         asks=0.5, dp=True, log=log)
        if isinstance(out, tuple):
            rz, problems = realise_checked(instance, oracle, out[1].schedules, verify)
            if not problems:
                inc.offer(rz, "backward", out[0])
                return True
            if log:
                log(f"routes built backwards timed, but the plan has {len(problems)} problems "
                    f"({problems[0]}); CP-SAT re-times them")
            return _retimed(instance, oracle, arcs, space, inc, verify, out[0], deadline)
        if not isinstance(out, Timed) or len(out.conflict) != 2:
            if log:
                log("routes built backwards: " + (
                    f"rigs block each other: {'; '.join(out.cycle[:2])}" if isinstance(out, Timed) else
                    f"no route for {steps.failed}" if steps.failed else "the coordination ran out of time"))
            return False
        (ra, ha), (rb, hb) = out.conflict
        if ra == rb or not ha or not hb or not (instance.may_drill(ra, hb) and instance.may_drill(rb, ha)):
            if log:  # a start or park pose or leg in the pair, or a hole the other rig may not drill
                log(f"routes built backwards: {'; '.join(out.cycle[:1])}; no two holes to swap")
            return False
        routes[ra] = [hb if h == ha else h for h in routes[ra]]
        routes[rb] = [ha if h == hb else h for h in routes[rb]]
        if log:
            log(f"routes built backwards: {ra} and {rb} block each other at {ha} and {hb}; swapped")
    return False


def _retimed(instance, oracle, arcs, space, inc: Incumbent, verify, built: Construction, deadline: float) -> bool:
    """CP-SAT re-times ``built`` (the ``times`` step of :mod:`.improve`); whether that gave a new best plan."""
    from .improve import _lns_step
    before = inc.best
    _lns_step(instance, oracle, arcs, space, inc, verify, built, "times", None,
              min(10.0, deadline - time.monotonic() - 0.5), [], 2, 0)
    return inc.best is not before


def _cp_turn(instance, oracle, arcs, space, inc: Incumbent, verify, deadline: float, every: bool = False,
             tried: dict[int, bool] | None = None) -> None:
    """The serpentines' turn with CP-SAT (:func:`_serpentines`, not quick), logged with its time."""
    t, before = time.monotonic(), inc.best
    _serpentines(instance, oracle, arcs, space, inc, verify, deadline, every=every, tried=tried)
    if inc.log:
        inc.log(f"{t - inc.t0:6.1f} s  serpentines with CP-SAT ({time.monotonic() - t:.1f} s): "
                + ("a better verified plan" if inc.best is not before else "none better verified"))


def _serpentines(instance, oracle, arcs, space, inc: Incumbent, verify, deadline: float,
                 quick: bool = False, every: bool = False, tried: dict[int, bool] | None = None) -> bool:
    """The serpentine constructions of a bench with rows as warm starts: each realised as it is,
    else timed by precedences, else re-timed by CP-SAT; the large benches' reverse-out runs routed
    and timed by :func:`.serpentine.timed_construction`. ``quick``: no CP-SAT; else with no verified
    construction the CP-SAT lazy loop starts from the first one; ``every``: every construction and
    the lazy loop are tried even after a verified plan (the best kept). Whether another
    turn may help: False when every construction was tried, none gave a plan and (up to
    ``SERPENTINE_HOLES`` holes) none was complete, so that none can seed CP-SAT either. ``tried``: the
    row runs of a large bench timed in earlier turns (see :func:`_timed_rows`; added to)."""
    if len(instance.targets) > SERPENTINE_HOLES:
        return _timed_rows(instance, oracle, arcs, space, inc, verify, deadline, tried=tried) is not False
    hint = None
    for snake in serpentines(instance, oracle, arcs, deadline=deadline - 1.0):
        hint = hint or snake.hint(instance, arcs)
        if _snake(instance, oracle, arcs, space, inc, verify, snake, deadline, quick) and not every:
            return True
        if time.monotonic() > deadline - 1.0:
            return True
    if quick:  # cut short by its deadline, the generator may have had more
        return hint is not None or time.monotonic() > deadline - 1.0
    # the CP-SAT lazy loop from the first construction (its routes, then its assignment, then free)
    if time.monotonic() > deadline - 1.0:
        return True
    if hint is None:
        hint = row_sweep_hint(instance, arcs, assign_blocks(instance, sweep_order(instance)))
    out = run_lazy(instance, oracle, arcs, space, lower_bound_s=inc.bound_s,
                   time_limit=max(0.1, deadline - time.monotonic()), workers=2, seed=0, verify=verify,
                   log=inc.log, hint=hint, t0=inc.t0, only=("routes pinned", "assignment pinned", "full"),
                   target_s=math.inf)
    inc.iterations += len(out.iterations)
    if out.best is not None:
        inc.offer(out.best, "serpentine")
    return True


def _timed_rows(instance, oracle, arcs, space, inc: Incumbent, verify, deadline: float,
                large: bool | None = None, tried: dict[int, bool] | None = None) -> bool | None:
    """The constructions of :func:`.serpentine.candidates` (``large``: the large benches' row runs and
    blocks) routed and timed by :func:`.serpentine.timed_construction`, the first verified one into
    ``inc`` (as stage "serpentine"): True when one was, None when the deadline came first, False when none was.
    ``tried``: the index of each construction timed before, True when it ran to its end (never
    timed again), False when a deadline cut it (timed again after every construction not yet
    timed); those timed now are added: a later turn goes on with the next ones rather than giving its
    time to a construction that already had a turn's worth. With ``tried``, a construction not timed
    yet may take ``RUN_S`` + ``RUN_PER_HOLE_S`` per hole at most, the time left going to the next
    ones; those cut are timed again after them with all the time left (on p600 the second of them
    takes every turn it is given and fails; the third verifies in 6-40 s)."""
    cap = RUN_S + RUN_PER_HOLE_S * len(instance.targets)
    for again in ((False,) if tried is None else (False, True)):
        for k, cand in enumerate(candidates(instance, large)):
            if tried is not None:  # ran to its end: never again; cut by a deadline: in the second pass only
                state = tried.get(k)  # None: not timed yet, True: ran to its end, False: cut
                if state or (state is None) == again:
                    continue
            t = time.monotonic()
            if t > deadline - 1.0:
                return None
            end = min(deadline, t + cap) if tried is not None and not again else deadline
            got = timed_construction(instance, oracle, arcs, space, cand, deadline=end - 0.5)
            cut = got is None and time.monotonic() > end - 1.0
            if tried is not None:
                tried[k] = not cut
            rz, problems = (None, None) if got is None else realise_checked(instance, oracle, got[1].schedules,
                                                                            verify)
            if inc.log:
                inc.log(f"row runs: construction {k + 1} ({time.monotonic() - t:.1f} s): " + (
                    ("out of time" if cut else "no timed routes") if got is None else
                    f"{len(problems)} violations" if problems else f"verified, TTC {rz.plan.ttc_s:.1f} s"))
            if got is not None and not problems:
                inc.offer(rz, "serpentine", got[0])
                return True
    return None if tried is not None and False in tried.values() else False


def _row_runs(instance, oracle, arcs, space, inc: Incumbent, verify, deadline: float) -> None:
    """The fallback of a bench of at most ``SERPENTINE_HOLES`` holes with no plan after the quick
    serpentines: the large benches' row runs and blocks (:func:`_timed_rows`), in a quick turn of
    their own; their plan held aside (``Incumbent.show``: the user has it at once, the stages go on as
    if there were none, and it is taken when the routing's first share of the time gave none, or at
    the end when it is better)."""
    t, aside = time.monotonic(), Incumbent(inc.t0, inc.bound_s)
    _timed_rows(instance, oracle, arcs, space, aside, verify, _quick_end(instance, deadline), large=True)
    if inc.log:
        inc.log(f"{t - inc.t0:6.1f} s  row runs ({time.monotonic() - t:.1f} s): " + (
            f"a verified plan, TTC {aside.best.plan.ttc_s:.1f} s, held aside" if aside.best else "none verified"))
    if aside.best is not None:
        inc.show(aside.best, "row runs", aside.construction)


def _quick_end(instance: Instance, deadline: float) -> float:
    """The end of a quick turn starting now (``time.monotonic()`` s)."""
    now = time.monotonic()
    return now + min(QUICK_SHARE * (deadline - now), QUICK_S + QUICK_PER_HOLE_S * len(instance.targets))


def _snake(instance, oracle, arcs, space, inc: Incumbent, verify, snake, deadline: float, quick: bool) -> bool:
    """One serpentine realised as it is, else timed by precedences, else (not ``quick``) re-timed by
    CP-SAT, into ``inc``; whether that gave a verified plan (from the re-timing: a new best one)."""
    rz, problems = realise_checked(instance, oracle, snake.schedules(instance), verify)
    if not problems:
        inc.offer(rz, "serpentine", snake)
        return True
    if not (rz.ok and all(getattr(v, "rule", "") == "rig-overlap" for v in problems)):
        return False
    tm = time_routes(instance, oracle, arcs, space, snake.routes())
    if tm.schedules is not None:
        rz, problems = realise_checked(instance, oracle, tm.schedules, verify)
        if not problems:
            inc.offer(rz, "serpentine", snake)
            return True
    return not quick and _retimed(instance, oracle, arcs, space, inc, verify, snake, deadline)
