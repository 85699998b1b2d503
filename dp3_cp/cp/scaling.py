"""The one time-scaling policy of the CP-SAT model: integer deciseconds.

CP-SAT works on integers. Every time and duration that enters the model goes
through these functions, and nowhere else is a scale factor written down.
Durations the model relies on for feasibility (motions, level, drill,
de-level) are rounded **up**, so a schedule that is feasible in units is
feasible in seconds; figures used to prove lower bounds are rounded **down**,
so a bound in units never exceeds the bound in seconds.
"""
from __future__ import annotations

import math

UNITS_PER_S = 10  #: model time unit = 0.1 s
_EPS = 1e-9


def up(seconds: float) -> int:
    """``seconds`` as whole units, rounded up (durations the schedule must allow)."""
    return int(math.ceil(seconds * UNITS_PER_S - _EPS))


def down(seconds: float) -> int:
    """``seconds`` as whole units, rounded down (figures used in lower bounds)."""
    return int(math.floor(seconds * UNITS_PER_S + _EPS))


def seconds(units: int | float) -> float:
    """Units back to seconds."""
    return float(units) / UNITS_PER_S
