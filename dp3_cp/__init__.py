"""dp3_cp: drill pattern planning for fleets of autonomous blast-hole drill rigs.

Data flows one way: instance -> motion oracle -> model (CP-SAT or search) ->
plan -> verify -> STN -> executive. This module re-exports the public API.
"""
from .errors import ExitCode, InfeasibleError, InputError, OutputExistsError
from .instance import Instance, Pose, Rig, RigModel, Rules, Settings, Target, load_instance, load_rig_model, save_instance
from .plan import Activity, Move, Plan, RigPlan, load_plan, save_plan
from .result import Result
from .verify import Violation, verify
from .check import CheckProblem, check_instance
from .cp import solve_cp
from .search import solve_search

__all__ = [
    "ExitCode", "InfeasibleError", "InputError", "OutputExistsError",
    "Instance", "Pose", "Rig", "RigModel", "Rules", "Settings", "Target",
    "load_instance", "load_rig_model", "save_instance",
    "Activity", "Move", "Plan", "RigPlan", "load_plan", "save_plan", "Result",
    "CheckProblem", "check_instance",
    "verify", "Violation",
    "solve_cp",
    "solve_search",
]
