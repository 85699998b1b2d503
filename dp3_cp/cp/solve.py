"""``solve_cp``: the CP-SAT planner end to end, its stages run in order within the time limit.

instance -> motion oracle (transition tables) -> :class:`~.arcs.Arcs` and
:class:`~.space.Space` -> reasons a bench cannot be solved (:mod:`.diagnose`)
-> lower bound (:mod:`.bounds`) -> routing (:mod:`.route`) and coordination
(:mod:`.coordinate`) in a lazy loop until a verified plan -> anytime
improvement (:mod:`.improve`) -> :class:`~dp3_cp.result.Result` with the best
plan the verifier accepted (and the ``pool`` of the best distinct ones).

The serpentine constructions (:mod:`.serpentine`) are extra warm starts on
benches with rows; no bench depends on them for a plan.
"""
from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Callable

from ..check import check_instance
from ..instance import Instance
from ..motion.api import MotionOracle
from ..realise import Realised
from ..result import FEASIBLE, INFEASIBLE, NO_PLAN, OPTIMAL, Result
from ..verify import verify as verify_plan
from .arcs import build_arcs, prune_options
from .bounds import lower_bound
from .diagnose import diagnose
from .improve import Incumbent, improve
from .route import Router
from .firstplan import first_plan
from .space import build_space

SOLVER_NAME = "cp-sat"
TABLE_SHARE = 0.35  #: share of the time limit the hole-to-hole tables may take (then they are cut short;
#: 0.35 rather than 0.5: more benches of the corpus verified and p150 in 3 runs of 3 at 60 s, README 2026-12-25)
MAX_OPTIONS = 60_000  #: hole-to-hole options kept in the model (the fastest per arc and origin heading)
#: events for ``progress``: {"stage": "tables", "done", "total"} and {"stage": "search", "elapsed_s",
#: "ttc_s", "bound_s", "improved_at_s"}
Progress = Callable[[dict], None]


def _oracle(instance: Instance, progress: Progress | None, workers: int) -> MotionOracle:
    """The default oracle (its tables built on ``workers`` processes), reporting its table building to
    ``progress`` when given."""
    from ..motion.oracle import Oracle
    if progress is None:
        return Oracle(instance, workers=workers)
    return Oracle(instance, workers=workers, progress=lambda done, total: progress(
        {"stage": "tables", "done": done, "total": total}))


def solve_cp(instance: Instance, time_limit: float = 60.0, workers: int = 2, seed: int = 0,
             log: Callable[[str], None] | None = None, oracle: MotionOracle | None = None,
             verify: Callable | None = None, initial: Realised | None = None,
             target_ttc_s: float | None = None, progress: Progress | None = None,
             pool: int = 1) -> Result:
    """Plan ``instance`` with the staged CP-SAT planner within ``time_limit`` seconds (tables included).

    Returns a :class:`Result`: status OPTIMAL (the verified plan meets the lower bound), FEASIBLE
    (a verified plan), INFEASIBLE (with the reasons in ``diagnosis``) or NO_PLAN (with what blocked
    the coordination). The plan, when there is one, passed ``verify``; ``lower_bound_s`` is the
    bound of :mod:`.bounds`, a bound on every plan. ``initial``: a verified plan to start from (e.g.
    the re-planned work of a run under execution), kept as the best plan until beaten.
    ``target_ttc_s``: stop as soon as a verified plan with a TTC of at most this (s) is found
    (``math.inf``: the first verified plan). ``progress`` receives the events of :data:`Progress`;
    ``pool``: keep this many best distinct verified plans in ``Result.pool``.
    """
    t0 = time.monotonic()
    deadline = t0 + time_limit
    verify = verify or verify_plan
    problems = check_instance(instance)
    if problems:
        return Result(SOLVER_NAME, INFEASIBLE, None, None, None, time.monotonic() - t0,
                      diagnosis=[str(p) for p in problems])
    oracle = oracle or _oracle(instance, progress, workers)
    if hasattr(oracle, "table_deadline"):
        oracle.table_deadline = t0 + TABLE_SHARE * time_limit
    arcs = build_arcs(instance, oracle)
    space = build_space(instance, oracle, arcs)
    t_tables = time.monotonic() - t0
    cut = oracle.unanswered() if hasattr(oracle, "unanswered") else 0
    cut_note = (f"the motion tables were cut short at {TABLE_SHARE:.0%} of the time limit ({cut} hole-to-hole "
                "queries unanswered; the plan uses the motions answered); a longer time limit, or --cache-dir "
                "DIR (a cut table is kept there and the next run goes on building it), gives the planner all")
    if log:
        log(f"motion tables: {arcs.count()} motions in {t_tables:.1f} s" + (f"; {cut_note}" if cut else ""))
    if progress:  # the search starts: a display closes its table bar now, also when the tables were cut
        progress({"stage": "search", "elapsed_s": t_tables, "ttc_s": None, "bound_s": None, "improved_at_s": None})
    if time.monotonic() > deadline and initial is None:
        return Result(SOLVER_NAME, NO_PLAN, None, None, None, time.monotonic() - t0, stats={"tables_s": t_tables},
                      diagnosis=[f"the motion tables alone took {t_tables:.0f} s of the {time_limit:g} s time limit; "
                                 "give a longer time limit, or keep the tables with --cache-dir and solve again"])
    reasons = diagnose(instance, arcs, space, oracle)
    if reasons:
        return Result(SOLVER_NAME, INFEASIBLE, None, None, None, time.monotonic() - t0, diagnosis=reasons)
    pruned = prune_options(arcs, MAX_OPTIONS)
    if log and pruned:
        log(f"model size: kept the {pruned} fastest motions per hole pair and heading")
    bound = lower_bound(instance, time_limit=min(5.0, max(0.5, 0.05 * time_limit)), workers=max(1, workers),
                        seed=seed)
    if bound.infeasible:
        return Result(SOLVER_NAME, INFEASIBLE, None, None, None, time.monotonic() - t0,
                      diagnosis=["no assignment of holes to rigs respects the forbid rules"])
    if log:
        log(f"lower bound {bound.ttc_s:.1f} s ({bound.relaxation})")
    inc = Incumbent(t0=t0, bound_s=bound.ttc_s, keep=max(1, pool), progress=progress, log=log)
    if initial is not None:
        inc.offer(initial, "given warm start")
    router = Router(instance, arcs)
    stuck = first_plan(instance, oracle, arcs, space, router, inc, verify, deadline, seed=seed,
                       target_s=target_ttc_s)
    inc.take_shown()  # a plan held aside that the stages after it did not better
    if not _done(inc, target_ttc_s):
        improve(instance, oracle, arcs, space, router, inc, verify, deadline, workers=workers, seed=seed)
    wall = time.monotonic() - t0
    stats = {"tables_s": t_tables, "pruned_to": pruned, "relaxation": bound.relaxation,
             "options": arcs.count(), "stages": inc.stages, "tables_unanswered": cut}
    if inc.best is None:
        return Result(SOLVER_NAME, NO_PLAN, None, None, bound.ttc_s, wall, iterations=inc.iterations,
                      diagnosis=list(stuck) + ([cut_note] if cut else []), stats=stats)
    ttc = inc.best.plan.ttc_s
    status = OPTIMAL if ttc <= bound.ttc_s + 1e-6 else FEASIBLE

    def stamped(rz: Realised):
        info = dict(rz.plan.solver)
        info.update({"name": SOLVER_NAME, "status": status, "wall_s": round(wall, 3),
                     "lower_bound_s": bound.ttc_s, "iterations": inc.iterations})
        return replace(rz.plan, solver=info)
    return Result(SOLVER_NAME, status, stamped(inc.best), ttc, bound.ttc_s, wall, iterations=inc.iterations,
                  time_to_first_s=inc.first_s, history=inc.history, stats=stats,
                  pool=[stamped(rz) for rz in inc.pool])


def _done(inc: Incumbent, target_s: float | None) -> bool:
    """Whether the search may stop: the best plan meets the bound or the caller's target."""
    if inc.best is None:
        return False
    enough = max((b for b in (inc.bound_s, target_s) if b is not None and not math.isnan(b)), default=None)
    return enough is not None and inc.best.plan.ttc_s <= enough + 1e-6
