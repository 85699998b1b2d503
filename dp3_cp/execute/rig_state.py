"""The state of one simulated rig: its mode and where it is in its chain of intervals.

Units: seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

HOLD, RUN, PARKED, REMOVED = "hold", "run", "parked", "removed"


@dataclass
class RigState:
    """Where one simulated rig is in its chain (times in s).

    ``mode`` HOLD: waiting to start interval ``k`` (arrived at ``arrived_t``); RUN: in
    interval ``k`` since ``start_t`` until ``end_t`` (``sched``: the sample times of a
    move piece); PARKED; REMOVED.
    """

    mode: str
    k: int
    arrived_t: float = 0.0
    start_t: float = 0.0
    end_t: float = 0.0
    sched: np.ndarray | None = None
    holds: dict[int, float] = field(default_factory=dict)  #: stops inside a move piece: row -> s
    blocked_until: float = -math.inf
    legs: list[Any] = field(default_factory=list)  #: executed legs: [kind, leg idx, data]
    removed_at: float | None = None
