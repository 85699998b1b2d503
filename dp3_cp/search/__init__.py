"""The heuristic meta-CSP search of Mansouri, Andreasson & Pecora 2016 (the DP3-solver), a baseline
planner sharing instance, oracle, plan realisation, verifier and Result with the CP-SAT planner."""
from .solve import solve_search

__all__ = ["solve_search"]
