"""Plans: the ``dp3-plan/1`` format of FORMATS.md as frozen dataclasses.

A plan holds, per rig, its legs in order: moves (a sampled bit path) and the
activities level, drill and de-level on a target. Inside the code a move's
path is a float array of shape (N, 5) with columns ``t`` (s), ``x``, ``y``
(m), ``heading`` (radians) and ``gear`` (+1 forward, -1 reverse, for the
stretch from that sample to the next); files carry the heading in degrees.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Union

import numpy as np

from .validate import Reader, describe, key_path, read_json, write_json

if TYPE_CHECKING:
    from .instance import Instance

PLAN_FORMAT = "dp3-plan/1"
ACTIVITY_KINDS = ("level", "drill", "delevel")
START, PARK = "start", "park"  #: the pseudo-targets at both ends of a rig's route
T, X, Y, H, G = range(5)  #: columns of a path array
#: the keys each object of the format may carry (``solver`` is free-form); others are reported
PLAN_KEYS = ("format", "instance", "ttc_s", "executed", "solver", "rigs")
RIG_PLAN_KEYS = ("id", "legs", "removed_at_s")
MOVE_KEYS = ("kind", "from", "to", "path")
ACTIVITY_KEYS = ("kind", "target", "t_start", "t_end")


@dataclass(frozen=True, eq=False)
class Move:
    """A motion from ``origin`` ("start" or a target id) to ``dest`` (a target id or "park")."""

    origin: str
    dest: str
    path: np.ndarray  #: (N, 5): t, x, y, heading (rad), gear

    @property
    def t_start(self) -> float:
        return float(self.path[0, T])

    @property
    def t_end(self) -> float:
        return float(self.path[-1, T])

    kind = "move"

    def to_json(self) -> dict:
        rows = [[round(float(r[T]), 6), round(float(r[X]), 6), round(float(r[Y]), 6),
                 round(math.degrees(float(r[H])), 6), int(r[G])] for r in self.path]
        return {"kind": "move", "from": self.origin, "to": self.dest, "path": rows}


@dataclass(frozen=True)
class Activity:
    """Level, drill or de-level on ``target`` from ``t_start`` to ``t_end`` (s)."""

    kind: str
    target: str
    t_start: float
    t_end: float

    def to_json(self) -> dict:
        return {"kind": self.kind, "target": self.target, "t_start": self.t_start, "t_end": self.t_end}


Leg = Union[Move, Activity]


@dataclass(frozen=True)
class RigPlan:
    """The legs of one rig, in order; ``removed_at_s`` for a rig taken off the bench."""

    id: str
    legs: tuple[Leg, ...]
    removed_at_s: float | None = None

    def moves(self) -> list[Move]:
        return [leg for leg in self.legs if isinstance(leg, Move)]

    def activities(self) -> list[Activity]:
        return [leg for leg in self.legs if isinstance(leg, Activity)]

    def drilled(self) -> list[str]:
        """Targets of this rig's drill legs, in order."""
        return [a.target for a in self.activities() if a.kind == "drill"]

    @property
    def t_end(self) -> float:
        """Time of this rig's last event (s)."""
        if not self.legs:
            return 0.0
        return max(leg.t_end for leg in self.legs)

    def to_json(self) -> dict:
        out: dict[str, Any] = {"id": self.id, "legs": [leg.to_json() for leg in self.legs]}
        if self.removed_at_s is not None:
            out["removed_at_s"] = self.removed_at_s
        return out


@dataclass(frozen=True)
class Plan:
    """A plan (or, with ``executed``, a record of what was done) for one instance."""

    instance: str
    ttc_s: float
    rigs: tuple[RigPlan, ...]
    solver: Mapping[str, Any] = field(default_factory=dict)
    executed: bool = False

    def rig(self, rig_id: str) -> RigPlan:
        for r in self.rigs:
            if r.id == rig_id:
                return r
        raise KeyError(rig_id)

    def drill_legs(self) -> dict[str, tuple[str, Activity]]:
        """Target id -> (rig id, drill leg), for every drill leg in the plan."""
        return {a.target: (r.id, a) for r in self.rigs for a in r.activities() if a.kind == "drill"}

    def to_json(self) -> dict:
        out: dict[str, Any] = {"format": PLAN_FORMAT, "instance": self.instance, "ttc_s": self.ttc_s}
        if self.executed:
            out["executed"] = True
        out["solver"] = dict(self.solver)
        out["rigs"] = [r.to_json() for r in self.rigs]
        return out


def computed_ttc(rigs: tuple[RigPlan, ...] | list[RigPlan]) -> float:
    """Time (s) when the last rig reaches park: the latest end of the last leg of the rigs
    not removed (docs/RULES.md rule 6; a removed rig never reaches park and does not count).
    """
    return max((r.t_end for r in rigs if r.removed_at_s is None), default=0.0)


# ---------------------------------------------------------------------------------------
# Loading and saving
# ---------------------------------------------------------------------------------------

def parse_plan(doc: Any, file: str) -> Plan:
    """A :class:`Plan` from a parsed ``dp3-plan/1`` document; every problem reported at once."""
    r = Reader(file)
    top = r.object(doc, "(top level)")
    r.raise_if_problems()
    assert top is not None
    r.known(top, "", PLAN_KEYS)
    r.format_tag(top, PLAN_FORMAT)
    instance = r.string(r.get(top, "instance", ""), "instance", "")
    ttc = r.number(r.get(top, "ttc_s", ""), "ttc_s", 0.0)
    executed = r.boolean(r.get(top, "executed", "", required=False), "executed", False)
    solver = r.object(r.get(top, "solver", "", required=False), "solver") or {}
    rigs: list[RigPlan] = []
    seen: set[str] = set()
    for k, rg in enumerate(r.list(r.get(top, "rigs", ""), "rigs") or []):
        p = f"rigs[{k}]"
        o = r.object(rg, p)
        if o is None:
            continue
        r.known(o, p, RIG_PLAN_KEYS)
        rid = r.string(r.get(o, "id", p), key_path(p, "id"))
        if rid is not None and rid in seen:
            r.problem(key_path(p, "id"), f"duplicate rig id {json.dumps(rid)}")
        seen.add(rid or "")
        removed = r.number(r.get(o, "removed_at_s", p, required=False), key_path(p, "removed_at_s"), None)
        legs: list[Leg] = []
        for j, lg in enumerate(r.list(r.get(o, "legs", p), key_path(p, "legs")) or []):
            leg = _parse_leg(r, lg, f"{p}.legs[{j}]")
            if leg is not None:
                legs.append(leg)
        rigs.append(RigPlan(rid or "", tuple(legs), removed))
    r.raise_if_problems()
    return Plan(instance or "", ttc if ttc is not None else 0.0, tuple(rigs), dict(solver), executed)


def _parse_leg(r: Reader, value: Any, p: str) -> Leg | None:
    o = r.object(value, p)
    if o is None:
        return None
    kind = r.string(r.get(o, "kind", p), key_path(p, "kind"))
    if kind is None:
        return None
    if kind in ACTIVITY_KINDS or kind == "move":
        r.known(o, p, MOVE_KEYS if kind == "move" else ACTIVITY_KEYS)
    if kind == "move":
        origin = r.string(r.get(o, "from", p), key_path(p, "from"))
        dest = r.string(r.get(o, "to", p), key_path(p, "to"))
        rows = r.list(r.get(o, "path", p), key_path(p, "path"))
        if rows is None or origin is None or dest is None:
            return None
        if not rows:
            r.problem(key_path(p, "path"), "expected at least one sample")
            return None
        arr = np.empty((len(rows), 5))
        ok = True
        for i, row in enumerate(rows):
            q = f"{p}.path[{i}]"
            if not isinstance(row, list) or len(row) != 5:
                r.problem(q, f"expected [t, x, y, heading_deg, gear], got {describe(row)}")
                ok = False
                continue
            vals = [r.number(v, f"{q}[{c}]") for c, v in enumerate(row)]
            if any(v is None for v in vals):
                ok = False
                continue
            if vals[4] not in (1.0, -1.0):
                r.problem(f"{q}[4]", f"expected gear 1 or -1, got {describe(row[4])}")
                ok = False
                continue
            arr[i] = [vals[0], vals[1], vals[2], math.radians(vals[3]), vals[4]]
        return Move(origin, dest, arr) if ok else None
    if kind in ACTIVITY_KINDS:
        target = r.string(r.get(o, "target", p), key_path(p, "target"))
        t0 = r.number(r.get(o, "t_start", p), key_path(p, "t_start"))
        t1 = r.number(r.get(o, "t_end", p), key_path(p, "t_end"))
        if None in (target, t0, t1):
            return None
        return Activity(kind, target, t0, t1)  # type: ignore[arg-type]
    r.problem(key_path(p, "kind"), f"expected one of move, level, drill, delevel, got {describe(kind)}")
    return None


def load_plan(path: str | Path) -> Plan:
    """Load and validate a ``dp3-plan/1`` file."""
    return parse_plan(read_json(path), str(path))


def plan_mismatch(instance: "Instance", plan: Plan) -> str | None:
    """Why ``plan`` is not a plan for ``instance`` (another bench), in one sentence; None when it fits.

    A plan fits when it names the instance and every rig and hole it mentions is in the instance
    (holes it leaves out are the verifier's business, not a mismatch).
    """
    rig_ids = {r.id for r in instance.rigs}
    target_ids = {t.id for t in instance.targets} | {START, PARK}
    rigs = sorted({rp.id for rp in plan.rigs} - rig_ids)
    holes: list[str] = []
    for rp in plan.rigs:
        for leg in rp.legs:
            for tid in ((leg.origin, leg.dest) if isinstance(leg, Move) else (leg.target,)):
                if tid not in target_ids and tid not in holes:
                    holes.append(tid)
    if plan.instance == instance.name and not rigs and not holes:
        return None
    parts = []
    if holes:
        parts.append(f"{len(holes)} of its holes ({_few(holes)}) are not in the instance")
    if rigs:
        parts.append(f"its rigs {_few(rigs)} are not in the instance")
    name = (f"the plan is for bench {plan.instance!r}, not {instance.name!r}" if plan.instance != instance.name
            else f"the plan names bench {instance.name!r} but does not fit it")
    return f"{name}" + (f": {'; '.join(parts)}" if parts else "") + "; give the plan made for this instance"


def _few(ids: list[str], n: int = 5) -> str:
    return ", ".join(ids[:n]) + (f", ... ({len(ids)} in all)" if len(ids) > n else "")


def check_plan_for(instance: "Instance", plan: Plan, file: str = "") -> None:
    """One InputError (exit 2) when ``plan`` is for another bench (see :func:`plan_mismatch`)."""
    why = plan_mismatch(instance, plan)
    if why is not None:
        from .errors import InputError, Problem

        raise InputError(Problem(file, "", why))


def load_plan_for(instance: "Instance", path: str | Path) -> Plan:
    """Load a plan file and check it is for ``instance``: what every command that takes a plan calls."""
    plan = load_plan(path)
    check_plan_for(instance, plan, str(path))
    return plan


def save_plan(plan: Plan, path: str | Path, *, overwrite: bool = False) -> None:
    """Write a plan as ``dp3-plan/1``; refuses to replace a file unless ``overwrite``."""
    write_json(plan.to_json(), path, overwrite=overwrite, indent=None)
