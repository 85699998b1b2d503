"""A plan as a per-hole schedule: one row per visit of a rig to a hole.

Columns (``SCHEDULE_COLUMNS``): ``hole``, ``rig``, ``order`` (1-based position
of the hole in the rig's sequence), ``heading_deg`` (the heading the rig stands
on the hole with, the arrival heading of the move to it, in [0, 360), CCW from
east), and the start and end times (s from the start of the plan) of
``level``, ``drill`` and ``delevel``. A hole no rig visits gets one row with
empty cells (so the file has a row for every hole of the instance); a hole of
an executed plan whose drilling was cut short by a breakdown and that another
rig drilled again has two rows. Rows come rig by rig, in sequence order, then
the unvisited holes. ``easting``, ``northing`` are the collar in the mine grid
(the instance's ``origin`` added back, or the ``origin`` given), ``elevation``
the collar elevation (empty when the instance has none). The CSV is written
with the standard library's ``csv``.
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from ..instance import Instance, wrap_deg
from ..plan import ACTIVITY_KINDS, H, Move, Plan, check_plan_for
from .holes import write_text

SCHEDULE_COLUMNS: tuple[str, ...] = ("hole", "rig", "order", "heading_deg", "level_start", "level_end",
                                     "drill_start", "drill_end", "delevel_start", "delevel_end", "easting",
                                     "northing", "elevation")


def check_plan_matches(instance: Instance, plan: Plan, file: str = "") -> None:
    """InputError unless ``plan`` is for ``instance`` (one message; :func:`dp3_cp.plan.check_plan_for`)."""
    check_plan_for(instance, plan, file)


def schedule_rows(instance: Instance, plan: Plan, origin: tuple[float, float] | None = None) -> list[dict[str, Any]]:
    """The schedule as dicts keyed by ``SCHEDULE_COLUMNS`` (missing values None; times s, heading deg,
    collar in the mine grid: ``origin`` m added, by default the instance's own)."""
    dx, dy = origin if origin is not None else (instance.origin or (0.0, 0.0))
    rows: list[dict[str, Any]] = []
    visited: set[str] = set()
    for rp in plan.rigs:
        last_move: Move | None = None
        current: dict[str, Any] | None = None
        order = 0
        for leg in rp.legs:
            if isinstance(leg, Move):
                last_move = leg
                current = None
                continue
            if leg.kind not in ACTIVITY_KINDS:
                continue
            if current is None or current["hole"] != leg.target:
                order += 1
                heading = None
                if last_move is not None and last_move.dest == leg.target:
                    heading = round(wrap_deg(math.degrees(float(last_move.path[-1, H]))), 6)
                current = dict.fromkeys(SCHEDULE_COLUMNS)
                current.update(hole=leg.target, rig=rp.id, order=order, heading_deg=heading)
                rows.append(current)
                visited.add(leg.target)
            current[f"{leg.kind}_start"] = leg.t_start
            current[f"{leg.kind}_end"] = leg.t_end
    for t in instance.targets:
        if t.id not in visited:
            row = dict.fromkeys(SCHEDULE_COLUMNS)
            row["hole"] = t.id
            rows.append(row)
    for row in rows:
        t = instance.target(row["hole"])
        row.update(easting=t.x + dx, northing=t.y + dy, elevation=t.elevation)
    return rows


_FULL = ("easting", "northing", "elevation")  #: written in full double precision


def _cell(v: Any, full: bool = False) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if not math.isfinite(v):
            return ""
        return repr(v) if full else f"{v:.3f}".rstrip("0").rstrip(".")
    return str(v)


def schedule_csv(instance: Instance, plan: Plan, origin: tuple[float, float] | None = None) -> str:
    """The schedule as CSV text (times to the millisecond, coordinates in full)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(SCHEDULE_COLUMNS)
    for row in schedule_rows(instance, plan, origin):
        w.writerow([_cell(row[c], c in _FULL) for c in SCHEDULE_COLUMNS])
    return out.getvalue()


def write_schedule_csv(instance: Instance, plan: Plan, path: str | Path, *, overwrite: bool = False,
                       origin: tuple[float, float] | None = None) -> Path:
    """Write the schedule CSV; refuses to replace a file unless ``overwrite``."""
    return write_text(schedule_csv(instance, plan, origin), path, overwrite=overwrite)


def drill_orders(plan: Plan) -> dict[str, list[str]]:
    """Rig id -> the holes it drills, in drilling order (a hole whose drilling a breakdown cut short is
    left to the rig that drilled it again)."""
    out: dict[str, list[str]] = {}
    for rp in plan.rigs:
        cut = rp.removed_at_s
        out[rp.id] = [a.target for a in rp.activities()
                      if a.kind == "drill" and (cut is None or a.t_end < cut - 1e-9)]
    return out
