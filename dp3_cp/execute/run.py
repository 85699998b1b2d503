"""Running a simulation end to end: ticks, the event log, resuming a killed run.

:func:`simulate` drives a :class:`~dp3_cp.execute.simulator.Simulator` tick by
tick (1 Hz of plan time, as fast as the machine goes), writes each tick to the
event log as it closes, and returns the executed plan with the TTC history.
With ``resume``, the complete ticks of an earlier log are applied again (the
log's header must match this run: same instance, plan and settings) and the run
goes on from there, appending to that log; the end is identical to an
uninterrupted run.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..errors import InputError, Problem, SimulationStalled
from ..instance import Instance
from ..plan import Plan
from .contingency import Contingency, from_json
from .durations import DurationModel
from .records import EventLog, make_header, plan_digest, read_log
from .replan import ParkPath, Planner, cp_planner, oracle_park_path, search_planner
from .simulator import Simulator

MAX_TICKS_FACTOR = 20.0  #: a run stops (as a deadlock) after this many times the planned TTC + 1 h


@dataclass(frozen=True)
class RunSettings:
    """Seed and noise of the duration model, contingencies, re-planning after breakdowns (CP-SAT time
    limit, s) and re-balancing past a TTC threshold (a fraction, e.g. 0.1 for 10 % over the reference)."""

    seed: int = 0
    noise: float = 0.0
    contingencies: tuple[Contingency, ...] = ()
    replan: bool = True
    replan_time_limit: float = 20.0  #: s of planning after the sub-instance's motion tables are built
    replan_threshold: float | None = None  #: re-balance when the TTC estimate exceeds the reference by this
    replan_solver: str = "cp"  #: "cp" (CP-SAT) or "search" (the paper's heuristic search)
    #: after a breakdown: "joint" (the orphans with every rig's remaining work, from where the rigs are;
    #: falls back to "append" when it finds no plan) or "append" (after the rigs' own work)
    replan_mode: str = "joint"

    def to_json(self) -> dict:
        return {"seed": self.seed, "noise": self.noise, "contingencies": [c.to_json() for c in self.contingencies],
                "replan": self.replan, "replan_time_limit": self.replan_time_limit,
                "replan_threshold": self.replan_threshold, "replan_solver": self.replan_solver,
                "replan_mode": self.replan_mode}

    @classmethod
    def from_json(cls, doc: dict) -> "RunSettings":
        thr = doc.get("replan_threshold")
        return cls(int(doc["seed"]), float(doc["noise"]), tuple(from_json(c) for c in doc["contingencies"]),
                   bool(doc["replan"]), float(doc["replan_time_limit"]), None if thr is None else float(thr),
                   str(doc.get("replan_solver", "cp")), str(doc.get("replan_mode", "joint")))


@dataclass
class RunResult:
    """The executed plan, planned and final TTC (s), TTC history [(t, ttc)], contingencies [(t, text)]."""

    executed: Plan
    planned_ttc: float
    final_ttc: float
    history: list[tuple[float, float]]
    contingency_log: list[tuple[float, str]]
    notes: list[str]
    ticks: int
    wall_s: float
    completed: bool
    simulator: Simulator = field(repr=False)


def simulate(instance: Instance, plan: Plan, settings: RunSettings = RunSettings(), *,
             log_path: str | Path | None = None, resume: str | Path | None = None,
             stop_after_ticks: int | None = None, planner: Planner | None = None,
             park_path: ParkPath | None = None, durations: DurationModel | None = None,
             progress: Callable[[float, float], None] | None = None) -> RunResult:
    """Simulate ``plan`` on ``instance``; see the module docstring.

    ``stop_after_ticks`` ends the run early (as if killed; the log keeps what was written).
    ``planner`` plans the orphaned holes after a breakdown or a re-balancing (default: CP-SAT, when
    ``settings.replan``); ``park_path`` gives a re-balanced rig its motion to park (default: the oracle);
    ``durations`` replaces the run's duration model (default: ``DurationModel(settings.seed, settings.noise)``).
    ``progress(t_s, ttc_s)`` is called after every tick (simulated time and TTC estimate, s).
    """
    t_wall = time.monotonic()
    sim = Simulator(instance, plan, durations or DurationModel(settings.seed, settings.noise), settings.contingencies)
    if settings.replan:
        make = search_planner if settings.replan_solver == "search" else cp_planner
        sim.planner = planner or make(settings.replan_time_limit, settings.seed)
        sim.replan_threshold = settings.replan_threshold
        sim.joint = settings.replan_mode == "joint"
        sim.park_path = park_path or oracle_park_path(instance)
    header = make_header(plan, settings.to_json())
    log: EventLog | None = None
    if resume is not None:
        content = read_log(resume)
        _check_header(content.header, header, str(resume))
        for rec in content.ticks:
            sim.replay(rec)
        log = EventLog.append_to(resume, content.valid_bytes)
    elif log_path is not None:
        log = EventLog.create(log_path, header)
    max_ticks = int(MAX_TICKS_FACTOR * sim.planned_ttc + 3600)
    n = 0
    try:
        while not sim.done:
            if stop_after_ticks is not None and n >= stop_after_ticks:
                break
            if sim.t > max_ticks:
                raise SimulationStalled(f"simulation did not finish by t={sim.t:.0f} s ({MAX_TICKS_FACTOR:g} x the planned TTC + 1 h): rigs waiting on each other, or a stop longer than that")
            rec = sim.tick()
            n += 1
            if log is not None:
                log.write({"t": rec.t, "events": rec.events, "ttc": rec.ttc})
            if progress is not None:
                progress(rec.t, rec.ttc)
    finally:
        if log is not None:
            log.close()
    ex = sim.executed_plan()
    return RunResult(ex, sim.planned_ttc, ex.ttc_s if sim.done else sim.executive.ttc(), list(sim.history),
                     list(sim.contingency_log), list(sim.notes), n, time.monotonic() - t_wall, sim.done, sim)


#: settings a log written before they existed ran with (its header lacks the key)
LEGACY_SETTINGS = {"replan_mode": "append"}


def _check_header(got: dict, want: dict, path: str) -> None:
    if got.get("instance") != want["instance"]:
        raise InputError(Problem(path, "instance", f"the log is of instance {got.get('instance')!r}, "
                                                   f"not {want['instance']!r}"))
    if got.get("plan_sha256") != want["plan_sha256"]:
        raise InputError(Problem(path, "plan_sha256", "the log was written for a different plan"))
    g, w = got.get("settings", {}), want["settings"]
    for key in w:
        had = g.get(key, LEGACY_SETTINGS.get(key))
        if json.dumps(had, sort_keys=True) != json.dumps(w[key], sort_keys=True):
            raise InputError(Problem(path, f"settings.{key}", f"the log has {json.dumps(had)}, this run "
                                                              f"{json.dumps(w[key])}: pass the same options"))


__all__ = ["RunSettings", "RunResult", "simulate", "plan_digest"]
