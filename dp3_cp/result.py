"""The outcome of a solver run, shared by the CP-SAT planner and the heuristic search."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .plan import Plan

#: statuses a solver reports
OPTIMAL, FEASIBLE, INFEASIBLE, NO_PLAN = "OPTIMAL", "FEASIBLE", "INFEASIBLE", "NO_PLAN"


@dataclass
class Result:
    """Best verified plan (or None), status, TTC and proven bound (s), wall time (s), statistics.

    ``status``: OPTIMAL (TTC equals the bound), FEASIBLE (a verified plan, gap open),
    INFEASIBLE (the bench has no plan; ``diagnosis`` says why), NO_PLAN (no verified
    plan within the time limit). ``history`` lists (wall_s, ttc_s, bound_s) as they improved.
    """

    solver: str
    status: str
    plan: Plan | None
    ttc_s: float | None
    lower_bound_s: float | None
    wall_s: float
    iterations: int = 0
    time_to_first_s: float | None = None
    diagnosis: list[str] = field(default_factory=list)
    history: list[tuple[float, float | None, float | None]] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)
    pool: list[Plan] = field(default_factory=list)  #: the best distinct verified plans, best first

    @property
    def gap(self) -> float | None:
        """Relative gap (ttc - bound) / ttc, or None without both."""
        if self.ttc_s is None or self.lower_bound_s is None or self.ttc_s <= 0:
            return None
        return max(0.0, (self.ttc_s - self.lower_bound_s) / self.ttc_s)

    def summary(self) -> str:
        """A few lines for people: status, TTC, bound, gap, time, iterations."""
        def fmt(v: float | None, unit: str = " s") -> str:
            return "-" if v is None else f"{v:.1f}{unit}"
        gap = "-" if self.gap is None else f"{100 * self.gap:.2f} %"
        lines = [f"solver      {self.solver}", f"status      {self.status}",
                 f"TTC         {fmt(self.ttc_s)}", f"lower bound {fmt(self.lower_bound_s)}",
                 f"gap         {gap}", f"wall time   {fmt(self.wall_s)}",
                 f"first plan  {fmt(self.time_to_first_s)}", f"iterations  {self.iterations}"]
        lines += [f"  {d}" for d in self.diagnosis]
        return "\n".join(lines)
