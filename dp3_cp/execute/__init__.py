"""Online execution: the plan's STN, the 1 Hz executive, the simulated bench, records.

- :mod:`.plan_stn`: plan -> STN (intervals per swept polygon, coordination and pile precedences);
- :mod:`.executive`: dispatching from the STN, posting what happened, the TTC estimate;
- :mod:`.simulator`: simulated rigs following their paths; contingencies; the executed plan;
- :mod:`.durations`: the seeded model of actual durations;
- :mod:`.contingency`: delays, unplanned stops, breakdowns (and their command-line syntax);
- :mod:`.replan`: re-planning the holes of a broken-down rig with the CP-SAT planner;
- :mod:`.records`: the event log (resume) and the TTC history;
- :mod:`.run`: :func:`simulate`, the whole run.
"""
from .contingency import Breakdown, Delay, Stop
from .plan_stn import PlanSTN, build_plan_stn
from .run import RunResult, RunSettings, simulate

__all__ = ["simulate", "RunSettings", "RunResult", "build_plan_stn", "PlanSTN", "Delay", "Stop", "Breakdown"]
