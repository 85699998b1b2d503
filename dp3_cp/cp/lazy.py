"""The lazy motion loop around CP-SAT.

CP-SAT has no lazy-constraint callbacks, so each iteration: build the model
from the options and cuts known so far, hint it with the last solution, solve
within a time budget (doubling from one iteration to the next), realise the
solution into a plan (:mod:`dp3_cp.realise`), check it for space-time
conflicts on the oracle's geometry (:mod:`.conflicts`) and with the verifier,
and add what excludes each violation: a no-overlap cut between two conflicting
items, a pile deadline, a ban of a transition the verifier rejects; transitions
the realisation had to re-plan around existing piles, and detours around the
piles of the transitions the solution used, become new options. The best plan
the verifier accepted is kept at every moment; the loop ends when a verified
plan is optimal for the model (or meets the lower bound) or time runs out.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from ortools.sat.python import cp_model

from ..instance import Instance
from ..motion.api import MotionOracle
from ..realise import Realised, realise
from . import scaling
from .arcs import Arcs
from .conflicts import cuts_from_violations, find_conflicts, route_cuts
from .model import PlanModel, add_cuts, build_model
from .solution import Solution, add_hint, items_of, read_solution, schedules
from .space import Space

FIRST_BUDGET_S = 6.0  #: time budget of a CP-SAT call (s), doubled whenever a call ends on its limit
STAGE_BUDGET_S = 8.0  #: time budget of a call with the construction or its routes pinned (s)
PINNED = ("construction", "routes pinned")  #: stages left as soon as their plan verifies
DETOURS_PER_ITERATION = 60  #: at most this many detour re-plans asked of the oracle per iteration


@dataclass
class Iteration:
    """One lazy iteration: CP-SAT status, model objective TTC and model bound (s), cuts added
    and in force, options added, whether its plan verified, wall time at its end (s)."""

    index: int
    status: str
    ttc_s: float | None
    model_bound_s: float | None
    cuts_added: int
    cuts_total: int
    options_added: int
    verified: bool
    violations: int
    wall_s: float


@dataclass
class LazyOutcome:
    """What the loop found: best verified realisation, its TTC and model values, the iterations, the history
    (wall s, ttc s, bound s), time to the first verified plan, and end state."""

    best: Realised | None = None
    best_ttc_s: float | None = None
    best_values: dict[str, int] | None = None  #: model values (by variable name) of the best plan
    iterations: list[Iteration] = field(default_factory=list)
    history: list[tuple[float, float | None, float | None]] = field(default_factory=list)
    time_to_first_s: float | None = None
    model_optimal: bool = False
    infeasible: bool = False
    cuts: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)


class _Progress(cp_model.CpSolverSolutionCallback):
    """Logs each incumbent of one CP-SAT call (objective TTC, model bound)."""

    def __init__(self, pm: PlanModel, log: Callable[[str], None] | None, t0: float, it: int):
        super().__init__()
        self.pm, self.log, self.t0, self.it, self.count = pm, log, t0, it, 0

    def on_solution_callback(self) -> None:
        self.count += 1
        if self.log is not None:
            ttc = scaling.seconds(self.value(self.pm.ttc))
            self.log(f"  iter {self.it}: model incumbent TTC {ttc:.1f} s "
                     f"({time.monotonic() - self.t0:.1f} s)")


def add_detours(instance: Instance, oracle: MotionOracle, arcs: Arcs, sol: Solution | None,
                limit: int, *, all_options: bool = False, deadline: float | None = None) -> int:
    """Ask the oracle for detours around the piles of the options a solution uses (or, with
    ``all_options``, of every option with a hit-set); add the ones found as new options. No new
    query once ``time.monotonic()`` passes ``deadline``."""
    wanted = []
    if all_options:
        for g, table in arcs.hole.items():
            for opts in table.values():
                wanted += [(g, o) for o in opts if o.touches]
        for r in arcs.start:
            wanted += [(r, o) for opts in arcs.start[r].values() for o in opts if o.touches]
            wanted += [(r, o) for opts in arcs.park[r].values() for o in opts if o.touches]
    elif sol is not None:
        for route in sol.routes.values():
            wanted += [(s.scope, s.option) for s in route.stops if s.option.touches]
            if route.park_option is not None and route.park_option.touches:
                wanted.append((route.park_scope, route.park_option))
    added = 0
    asked = 0
    for scope, opt in wanted:
        key = (scope, opt.origin, opt.dest, opt.touches)
        if key in arcs.replanned:
            continue
        if asked >= limit or (deadline is not None and time.monotonic() > deadline):
            break
        asked += 1
        rig = arcs.groups[scope][0] if scope in arcs.groups else scope
        tr = oracle.transition(rig, opt.origin, opt.dest, opt.touches)
        new = None
        if tr is not None and not (frozenset(tr.touches) & opt.touches):
            new, fresh = arcs.add(scope, tr)
            new = new if fresh else None
            added += fresh
        arcs.replanned[key] = new
    return added


def _stages(hint: dict[str, int] | None) -> list[tuple[str, dict[str, int] | None]]:
    """The model stages of the loop: the construction pinned (routes, headings and options: only
    the times are free), its routes pinned (assignment and order), the assignment pinned, then the
    full model."""
    out: list[tuple[str, dict[str, int] | None]] = []
    if hint and any(k.startswith("o_") for k in hint):
        out.append(("construction", {k: v for k, v in hint.items() if k.startswith(("x_", "skip_"))
                                     or (k.startswith(("h_", "o_")) and v == 1)}))
    if hint:
        out.append(("routes pinned", {k: v for k, v in hint.items() if k.startswith(("x_", "skip_"))}))
        out.append(("assignment pinned", {k: v for k, v in hint.items() if k.startswith("skip_")}))
    out.append(("full", None))
    return out


def run_lazy(instance: Instance, oracle: MotionOracle, arcs: Arcs, space: Space, *,
             lower_bound_s: float, time_limit: float, workers: int, seed: int,
             verify: Callable, log: Callable[[str], None] | None = None,
             hint: dict[str, int] | None = None, t0: float | None = None,
             solver_name: str = "cp-sat", zones: dict[str, set[str]] | None = None,
             initial: Realised | None = None, initial_s: float | None = None,
             only: tuple[str, ...] | None = None, cuts: list | None = None,
             target_s: float | None = None,
             stages: list[tuple[str, dict[str, int] | None]] | None = None) -> LazyOutcome:
    """Run the loop until a verified plan is optimal for the full model (or meets the lower bound,
    or has a TTC of at most ``target_s`` s) or ``time_limit`` (s) is spent.

    Stages (:func:`_stages`): CP-SAT first only chooses headings and times along the
    constructive routes, then also the order within the constructive assignment, then everything;
    a stage is left when it is solved to optimality with a verified plan, or when it has no
    solution (a pinned stage cut off by the lazy cuts). Budgets start at ``FIRST_BUDGET_S`` and
    double whenever a call ends on its time limit. ``initial``: a verified plan found before the
    loop (the constructive solution), kept as the best plan until the loop beats it; ``initial_s``:
    when it was found (s since ``t0``; default: now). ``only``: run just these stages (by label);
    ``cuts``: cuts known from an earlier run (valid whatever the stage: they come from geometry).
    ``lower_bound_s`` may be None (not known yet: the model then gets no bound). ``stages``:
    (label, pinned variable values) to run instead of those derived from ``hint`` (a
    neighbourhood of :mod:`.improve`: everything outside it pinned).
    """
    t0 = time.monotonic() if t0 is None else t0
    deadline = time.monotonic() + time_limit
    out = LazyOutcome()
    if initial is not None:
        out.best, out.best_ttc_s = initial, initial.plan.ttc_s
        out.time_to_first_s = time.monotonic() - t0 if initial_s is None else initial_s
        out.history.append((out.time_to_first_s, out.best_ttc_s, lower_bound_s))
    lb_u = scaling.down(lower_bound_s or 0.0)
    #: a verified plan this short (s) ends the loop: the bound, or the caller's target if larger
    enough_s = max((b for b in (lower_bound_s, target_s) if b is not None), default=None)
    cuts = list(cuts or [])
    values = dict(hint or {})
    if stages is None:
        stages = [st for st in _stages(hint) if only is None or st[0] in only]
    stage = 0
    budget = FIRST_BUDGET_S
    it = 0
    retried_infeasible = False
    eager_done = False
    while time.monotonic() < deadline - 0.5 and stage < len(stages) and not _enough(out, enough_s):
        it += 1
        label, fixed = stages[stage]
        full = fixed is None
        pm = build_model(instance, arcs, space, cuts=cuts, lower_bound_u=lb_u, zones=zones, fixed=fixed)
        if label == "construction" and not eager_done:
            eager_done = True
            known = set(cuts)
            eager = [c for c in route_cuts(pm, oracle, fixed) if c not in known]
            add_cuts(pm, eager)
            cuts += eager
        if values:
            add_hint(pm, values)
        solver = cp_model.CpSolver()
        limit = min(STAGE_BUDGET_S if label in PINNED else budget, deadline - time.monotonic())
        solver.parameters.max_time_in_seconds = max(0.05, limit)
        solver.parameters.num_workers = max(1, workers)
        solver.parameters.random_seed = seed
        # probing and symmetry detection cost the unpinned models most of a budget (bench76: 15 s of
        # presolve on 2 loaded cores) for nothing the hint does not already give
        solver.parameters.cp_model_probing_level = 0
        solver.parameters.symmetry_level = 0
        status = solver.solve(pm.model, _Progress(pm, log, t0, it))
        name = solver.status_name(status)
        wall = time.monotonic() - t0
        if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
            added = 0
            if status == cp_model.INFEASIBLE and full and not cuts and not retried_infeasible:
                retried_infeasible = True
                added = add_detours(instance, oracle, arcs, None, 10 ** 6, all_options=True, deadline=deadline - 0.5)
            out.iterations.append(Iteration(it, f"{name} ({label})", None, None, 0, len(cuts), added, False, 0,
                                            wall))
            if log:
                log(f"iter {it}: {name} ({label}, {limit:.1f} s)"
                    + (f"; {added} detours around piles added" if added else ""))
            if not full:
                stage += 1
            elif status == cp_model.INFEASIBLE and not added:
                out.infeasible = not cuts
                break
            elif status != cp_model.INFEASIBLE:
                budget *= 2
            continue
        sol = read_solution(pm, solver)
        values = sol.values
        rz = realise(instance, oracle, schedules(pm, sol),
                     solver={"name": solver_name, "status": "FEASIBLE", "lower_bound_s": lower_bound_s})
        options_added = 0
        for (rid, o, d, piles, tr) in rz.replanned:
            if tr is not None:
                options_added += arcs.add(arcs.scope(rid, o, d), tr)[1]
        violations = verify(instance, rz.plan) if rz.ok else ["realisation failed"]
        verified = rz.ok and not violations
        new_cuts: list = []
        if verified:
            ttc = rz.plan.ttc_s
            if out.best_ttc_s is None or ttc < out.best_ttc_s - 1e-9:
                out.best, out.best_ttc_s, out.best_values = rz, ttc, dict(sol.values)
                out.history.append((wall, ttc, lower_bound_s))
                if out.time_to_first_s is None:
                    out.time_to_first_s = wall
        else:
            new_cuts = [c for c in find_conflicts(pm, oracle, sol) if c not in cuts]
            if rz.ok:
                new_cuts += [c for c in cuts_from_violations(pm, sol, violations, _leg_items(pm, sol))
                             if c not in cuts and c not in new_cuts]
            cuts += new_cuts
        options_added += add_detours(instance, oracle, arcs, sol, DETOURS_PER_ITERATION, deadline=deadline - 0.5)
        out.iterations.append(Iteration(it, f"{name} ({label})", scaling.seconds(sol.ttc_u), None,
                                        len(new_cuts), len(cuts), options_added, verified, len(violations), wall))
        if log:
            best = "-" if out.best_ttc_s is None else f"{out.best_ttc_s:.1f} s"
            gap = "-" if out.best_ttc_s is None or lower_bound_s is None else \
                f"{100 * max(0.0, out.best_ttc_s - lower_bound_s) / out.best_ttc_s:.2f} %"
            bnd = "-" if lower_bound_s is None else f"{lower_bound_s:.1f} s"
            log(f"iter {it}: {name} ({label}) model TTC {scaling.seconds(sol.ttc_u):.1f} s, plan "
                f"{'verified' if verified else f'{len(violations)} violations ({_rules(violations)})'}, +{len(new_cuts)} cuts "
                f"({len(cuts)} total), +{options_added} options | best {best}, bound {bnd}, "
                f"gap {gap}, {wall:.1f} s")
        if _enough(out, enough_s):
            break
        if not verified and not new_cuts and not options_added:
            if not full:
                stage += 1
                continue
            if log:
                log(f"iter {it}: plan rejected but no cut found; stopping")
            break
        if verified and label in PINNED:
            stage += 1
        elif verified and status == cp_model.OPTIMAL and not options_added:
            if full:
                out.model_optimal = True
                break
            stage += 1
        elif status == cp_model.FEASIBLE and verified:
            budget *= 2
    out.cuts = cuts
    out.stats = {"options": arcs.count()}
    return out


def _enough(out: LazyOutcome, enough_s: float | None) -> bool:
    """Whether the best verified plan so far is short enough to stop (TTC <= ``enough_s`` s)."""
    return out.best_ttc_s is not None and enough_s is not None and out.best_ttc_s <= enough_s + 1e-6


def _rules(violations) -> str:
    return ", ".join(sorted({getattr(v, "rule", str(v)) for v in violations}))


def _leg_items(pm: PlanModel, sol: Solution) -> dict[str, list]:
    """Per rig, the item of each plan leg (moves carry their option's item; activities None)."""
    out = {}
    for r, route in sol.routes.items():
        legs: list = []
        for item, _, _, _ in items_of(pm, route):
            if item.kind in ("move", "direct"):
                legs.append(item)
            elif item.kind == "dwell":
                legs += [None, None, None]
        out[r] = legs
    return out
