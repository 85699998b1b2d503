"""One robust run as a self-contained work item: (instance, plan, seed, options) -> a plain-data record.

:func:`run_one` draws the run's scenario (:mod:`.scenarios`), simulates the
plan through it (:func:`dp3_cp.execute.run.simulate`) and checks the executed
plan with the verifier. Whatever happens - a rule broken, a stalled run, an
exception inside the simulator - the run comes back as a record with
``ok: False`` and the reason; a run is never dropped. Records hold only
numbers, strings, lists and dicts, so they cross process and machine
boundaries (Dask) and compare equal when the same run is done twice: the wall
and CPU times are kept apart in ``wall_s`` and ``cpu_s`` (s) and are not part of the statistics.

What a record measures (times in s):

* ``ttc_s``: the executed TTC (the executed plan's, rule 6);
* ``replanned``: a re-plan happened (after a breakdown);
* ``idle_share``: per rig, the share of the run (its TTC; for a broken-down
  rig the time it was on the bench) in which the rig was neither driving nor
  levelling, drilling or de-levelling: waiting for another rig, stopped, or
  parked before the end. A drill held until a motion near its pile is over
  counts as drilling (the executed plan does not tell the two apart);
* ``critical``: the rig that parked last (the one the TTC is measured at).
"""
from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field

import numpy as np

from ..errors import SimulationStalled
from ..execute.replan import cp_planner, search_planner
from ..execute.run import RunSettings, simulate
from ..instance import Instance
from ..plan import Activity, Move, Plan
from ..verify import verify
from .scenarios import Uncertainty, draw

MAX_VIOLATIONS = 5  #: violations kept (as text) in a failed run's record


@dataclass(frozen=True)
class RunOptions:
    """Options shared by every run: the uncertainty, re-planning after breakdowns (time limit s, solver),
    and the motion-table cache directory the re-planner reads and writes (None: none)."""

    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    replan: bool = True
    replan_time_limit: float = 10.0
    replan_solver: str = "cp"
    cache_dir: str | None = None

    def to_json(self) -> dict:
        return {"uncertainty": self.uncertainty.to_json(), "replan": self.replan,
                "replan_time_limit": self.replan_time_limit, "replan_solver": self.replan_solver,
                "cache_dir": self.cache_dir}


@dataclass(frozen=True)
class RunItem:
    """One work item: run ``seed`` of plan number ``plan`` (an index into the shared list of plans)."""

    plan: int
    seed: int


def busy_s(legs) -> float:
    """Time (s) a rig's executed legs spend driving (samples that move) or in an activity."""
    total = 0.0
    for leg in legs:
        if isinstance(leg, Activity):
            total += leg.t_end - leg.t_start
        elif isinstance(leg, Move):
            p = leg.path
            if len(p) > 1:
                moved = np.any(np.abs(np.diff(p[:, 1:4], axis=0)) > 1e-9, axis=1)
                total += float(np.sum(np.diff(p[:, 0])[moved]))
    return total


def _measures(executed: Plan) -> tuple[dict[str, float], str | None]:
    """Per-rig idle share and the critical rig of an executed plan (see the module docstring)."""
    ttc = executed.ttc_s
    idle: dict[str, float] = {}
    last, critical = -np.inf, None
    for rp in executed.rigs:
        span = rp.removed_at_s if rp.removed_at_s is not None else ttc
        idle[rp.id] = 0.0 if span <= 0 else round(max(0.0, 1.0 - busy_s(rp.legs) / span), 9)
        if rp.removed_at_s is None and rp.legs and rp.t_end > last + 1e-9:
            last, critical = rp.t_end, rp.id
    return idle, critical


def run_one(item: RunItem, *, instance: Instance, plans: list[Plan], options: RunOptions) -> dict:
    """The record of one run (see the module docstring); never raises for what happens inside the run."""
    plan = plans[item.plan]
    t0, c0 = time.monotonic(), time.process_time()
    rec: dict = {"plan": item.plan, "seed": item.seed, "ok": False, "ttc_s": None, "planned_ttc_s": None,
                 "replanned": False, "idle_share": {}, "critical": None, "failure": None, "violations": [],
                 "contingencies": []}
    try:
        sc = draw(instance, plan, item.seed, options.uncertainty)
        rec["contingencies"] = [f"{type(c).__name__.lower()} {c}" for c in sc.contingencies]
        settings = RunSettings(item.seed, 0.0, sc.contingencies, options.replan, options.replan_time_limit,
                               None, options.replan_solver)
        planner = None
        if options.replan:
            make = search_planner if options.replan_solver == "search" else cp_planner
            planner = make(options.replan_time_limit, item.seed, cache_dir=options.cache_dir)
        res = simulate(instance, plan, settings, planner=planner, durations=sc.durations)
        rec["planned_ttc_s"] = round(res.planned_ttc, 6)
        rec["replanned"] = any(what == "re-plan" for _, what in res.contingency_log)
        ex = res.executed
        rec["ttc_s"] = round(ex.ttc_s, 6)
        rec["idle_share"], rec["critical"] = _measures(ex)
        problems = verify(instance, ex)
        if problems:
            rec["failure"] = f"executed plan breaks {len(problems)} rule(s)"
            rec["violations"] = [str(v) for v in problems[:MAX_VIOLATIONS]]
        else:
            rec["ok"] = True
    except SimulationStalled as exc:
        rec["failure"] = f"stalled: {exc}"
    except Exception as exc:  # noqa: BLE001 - a run that crashes is reported, not lost
        rec["failure"] = f"error: {type(exc).__name__}: {exc}"
        rec["violations"] = traceback.format_exc().splitlines()[-MAX_VIOLATIONS:]
    rec["wall_s"], rec["cpu_s"] = time.monotonic() - t0, time.process_time() - c0
    return rec
