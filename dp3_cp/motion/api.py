"""The motion oracle's public types: what the planners (CP-SAT, search) and the
plan realisation see of the motion layer.

The solvers never look at how a path was found; they see endpoints, a
transition's duration (s), its sweep polygons with their time offsets, and the
set of holes whose piles the motion would touch. Swapping the path planner
leaves the models untouched.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from shapely.geometry import Polygon

from ..instance import Pose

HOLE, START, PARK = "hole", "start", "park"


@dataclass(frozen=True, order=True)
class Endpoint:
    """Where a motion begins or ends: a hole with a heading index on the grid, or a rig's start / park pose."""

    kind: str  #: HOLE, START or PARK
    ref: str  #: target id (HOLE) or rig id (START, PARK)
    heading: int = -1  #: index on the instance's heading grid (HOLE only)

    @staticmethod
    def hole(target_id: str, heading: int) -> "Endpoint":
        return Endpoint(HOLE, target_id, heading)

    @staticmethod
    def start(rig_id: str) -> "Endpoint":
        return Endpoint(START, rig_id)

    @staticmethod
    def park(rig_id: str) -> "Endpoint":
        return Endpoint(PARK, rig_id)

    @property
    def is_hole(self) -> bool:
        return self.kind == HOLE


@dataclass(frozen=True, eq=False)
class Transition:
    """A kinematically feasible motion between two endpoints, and what it occupies.

    ``path`` is (N, 5): t (s from the start of the motion), x, y (m), heading (rad),
    gear (+1/-1 for the stretch to the next sample); samples at most 0.5 m apart,
    first sample the origin pose, last the destination pose, gear changes held for
    the rig's ``gear_change_s``. ``sweeps[k]`` is a convex polygon covering the
    footprint while ``sweep_times[k, 0] <= t <= sweep_times[k, 1]``.
    ``touches``: holes (other than the origin) whose pile disc the motion's footprints
    would touch; ``avoided``: the piles it was planned around.
    """

    origin: Endpoint
    dest: Endpoint
    duration_s: float
    length_m: float
    cusps: int
    path: np.ndarray
    sweeps: tuple[Polygon, ...]
    sweep_times: np.ndarray
    touches: frozenset[str] = frozenset()
    avoided: frozenset[str] = frozenset()
    family: str = ""  #: which candidate family of the planner produced it


@dataclass
class TransitionTable:
    """All transitions found for one rig model and a set of rigs, keyed by (origin, dest)."""

    model_name: str
    transitions: dict[tuple[Endpoint, Endpoint], Transition]
    dwell_touches: dict[Endpoint, frozenset[str]]  #: holes whose piles the footprint on a hole endpoint touches
    stats: dict[str, float] = field(default_factory=dict)

    def out_of(self, origin: Endpoint) -> list[Transition]:
        return [t for (o, _), t in self.transitions.items() if o == origin]


class MotionOracle(Protocol):
    """What the solvers ask of the motion layer (one oracle serves every rig model of an instance)."""

    def pose(self, endpoint: Endpoint) -> Pose:
        """The bit pose of an endpoint."""

    def footprint(self, endpoint: Endpoint, rig_id: str) -> Polygon:
        """The footprint of rig ``rig_id`` standing on an endpoint."""

    def transition(self, rig_id: str, origin: Endpoint, dest: Endpoint,
                   piles: frozenset[str] = frozenset()) -> Transition | None:
        """The fastest motion found for rig ``rig_id`` from ``origin`` to ``dest`` that touches none of
        ``piles`` (target ids), or None when the planner finds none."""

    def table(self, rig_id: str) -> TransitionTable:
        """The transition table of rig ``rig_id`` (built once per rig model and start/park poses; cached)."""
