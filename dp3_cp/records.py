"""Rig models, targets, rigs and instances: the records of the ``dp3-rig/1`` and ``dp3-instance/1``
formats of FORMATS.md as frozen dataclasses, each written back by its ``to_json``, and the keys each
object of the two formats may carry. Reading and validating files is :mod:`dp3_cp.instance`'s.

Units: metres, seconds. Headings are degrees in files and radians in code (``Pose.heading``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np
from shapely.geometry import Polygon

RIG_FORMAT = "dp3-rig/1"
INSTANCE_FORMAT = "dp3-instance/1"
HEADING_TOL_DEG = 1e-6  #: tolerance when matching a heading to the grid (degrees)

#: the keys each object of the two formats may carry (anything else is reported, with the nearest of these)
RIG_KEYS = ("format", "name", "length", "width", "bit_to_front", "min_turn_radius", "max_speed", "reverse_speed",
            "gear_change_s", "level_s", "delevel_s", "drill_rate", "pile_radius", "source", "drill_rates")
DRILL_RATE_KEYS = ("diameter_mm", "drill_rate")
INSTANCE_KEYS = ("format", "name", "description", "origin", "geofence", "obstacles", "targets", "rigs", "models",
                 "settings", "rules")
TARGET_KEYS = ("id", "x", "y", "depth", "drill_s", "diameter_mm", "type", "status", "elevation", "dip_deg",
               "bearing_deg")
RIG_ENTRY_KEYS = ("id", "model", "start", "park")
POSE_KEYS = ("x", "y", "heading_deg")
ORIGIN_KEYS = ("x", "y")
SETTINGS_KEYS = ("headings", "heading_offset_deg", "default_depth")
RULES_KEYS = ("drill_last", "forbid", "headings")


def wrap_deg(angle: float) -> float:
    """An angle in degrees wrapped to [0, 360)."""
    a = math.fmod(angle, 360.0)
    return a + 360.0 if a < 0 else (0.0 if a == 360.0 else a)


def angle_diff_deg(a: float, b: float) -> float:
    """Smallest absolute difference between two angles in degrees, in [0, 180]."""
    d = abs(wrap_deg(a) - wrap_deg(b))
    return min(d, 360.0 - d)


@dataclass(frozen=True)
class Pose:
    """Drill-bit position (m) and centre-line heading (radians, CCW from +x)."""

    x: float
    y: float
    heading: float

    @property
    def heading_deg(self) -> float:
        return math.degrees(self.heading)

    @classmethod
    def from_deg(cls, x: float, y: float, heading_deg: float) -> "Pose":
        return cls(float(x), float(y), math.radians(heading_deg))

    def to_json(self) -> dict:
        return {"x": self.x, "y": self.y, "heading_deg": round(wrap_deg(self.heading_deg), 9)}


@dataclass(frozen=True)
class RigModel:
    """A rig class (``dp3-rig/1``). Lengths m, speeds m/s, times s, drill rate m/min."""

    name: str
    length: float
    width: float
    bit_to_front: float
    min_turn_radius: float
    max_speed: float
    reverse_speed: float
    gear_change_s: float
    level_s: float
    delevel_s: float
    drill_rate: float
    pile_radius: float
    source: str = ""
    #: optional penetration rates per bit diameter: ((diameter mm, m/min), ...) by increasing diameter
    drill_rates: tuple[tuple[float, float], ...] = ()

    @property
    def bit_to_rear(self) -> float:
        """Distance from the bit back to the rear edge of the footprint (m)."""
        return self.length - self.bit_to_front

    @property
    def max_curvature(self) -> float:
        """Curvature bound 1 / min_turn_radius (1/m)."""
        return 1.0 / self.min_turn_radius

    def rate_for(self, diameter_mm: float | None = None) -> float:
        """Penetration rate (m/min) with a bit of ``diameter_mm``: ``drill_rate`` when the diameter or
        the model's ``drill_rates`` are not given, else interpolated linearly between the listed
        diameters (the first / last rate outside them)."""
        if diameter_mm is None or not self.drill_rates:
            return self.drill_rate
        d, r = zip(*self.drill_rates)
        return float(np.interp(diameter_mm, d, r))

    def drill_time(self, depth: float, diameter_mm: float | None = None) -> float:
        """Nominal drilling time (s) of a hole ``depth`` metres deep (bit ``diameter_mm``, see :meth:`rate_for`)."""
        return depth / self.rate_for(diameter_mm) * 60.0

    def to_json(self) -> dict:
        return {
            "format": RIG_FORMAT,
            "name": self.name,
            "length": self.length,
            "width": self.width,
            "bit_to_front": self.bit_to_front,
            "min_turn_radius": self.min_turn_radius,
            "max_speed": self.max_speed,
            "reverse_speed": self.reverse_speed,
            "gear_change_s": self.gear_change_s,
            "level_s": self.level_s,
            "delevel_s": self.delevel_s,
            "drill_rate": self.drill_rate,
            "pile_radius": self.pile_radius,
            "source": self.source,
            **({"drill_rates": [{"diameter_mm": d, "drill_rate": r} for d, r in self.drill_rates]}
               if self.drill_rates else {}),
        }


@dataclass(frozen=True)
class Target:
    """A drill target: collar position (m), depth (m), optional drilling time override (s).

    Optional facts from the mine's drill plan, carried through to exports: bit ``diameter_mm``,
    hole ``type`` and ``status`` (free text as the file gives them), collar ``elevation`` (m),
    ``dip_deg`` (below horizontal, 90 = vertical) and ``bearing_deg`` (compass bearing of the toe
    from the collar, clockwise from grid north) of an inclined hole.
    """

    id: str
    x: float
    y: float
    depth: float
    drill_s: float | None = None
    diameter_mm: float | None = None
    type: str | None = None
    status: str | None = None
    elevation: float | None = None
    dip_deg: float | None = None
    bearing_deg: float | None = None

    def to_json(self) -> dict:
        out: dict[str, Any] = {"id": self.id, "x": self.x, "y": self.y, "depth": self.depth}
        for key in TARGET_KEYS[4:]:
            v = getattr(self, key)
            if v is not None:
                out[key] = v
        return out


@dataclass(frozen=True)
class Rig:
    """A rig on the bench: its model name, start pose and park pose.

    ``start_on_hole``: the start pose is the bit on a hole the rig has just drilled (a re-plan
    under execution, :mod:`dp3_cp.execute.replan`): that hole's pile (a disc of the model's
    ``pile_radius`` m around the start position) exists; the rig leaves it in reverse as from any
    drilled hole, exempt from its own pile only while it backs out, and every other motion keeps
    clear of it. In memory only: not part of the ``dp3-instance/1`` format (never written).
    """

    id: str
    model: str
    start: Pose
    park: Pose
    start_on_hole: bool = False

    def to_json(self) -> dict:
        return {"id": self.id, "model": self.model, "start": self.start.to_json(), "park": self.park.to_json()}


@dataclass(frozen=True)
class Settings:
    """Heading grid (count and offset in degrees) and default hole depth (m)."""

    headings: int = 8
    heading_offset_deg: float = 0.0
    default_depth: float = 15.0

    def heading_grid_deg(self) -> tuple[float, ...]:
        """The approach headings of the grid, in degrees, in [0, 360)."""
        step = 360.0 / self.headings
        return tuple(wrap_deg(self.heading_offset_deg + k * step) for k in range(self.headings))

    def grid_index(self, heading_deg: float) -> int | None:
        """Index of ``heading_deg`` on the grid, or None when it is off the grid."""
        for k, h in enumerate(self.heading_grid_deg()):
            if angle_diff_deg(h, heading_deg) <= HEADING_TOL_DEG:
                return k
        return None

    def to_json(self) -> dict:
        return {
            "headings": self.headings,
            "heading_offset_deg": self.heading_offset_deg,
            "default_depth": self.default_depth,
        }


def _frozen_map(d: Mapping) -> Mapping:
    return MappingProxyType(dict(d))


@dataclass(frozen=True)
class Rules:
    """Operator rules: holes drilled last, holes a rig must not drill, heading restrictions (deg)."""

    drill_last: tuple[str, ...] = ()
    forbid: Mapping[str, frozenset[str]] = field(default_factory=lambda: _frozen_map({}))
    headings: Mapping[str, tuple[float, ...]] = field(default_factory=lambda: _frozen_map({}))

    def is_empty(self) -> bool:
        return not (self.drill_last or self.forbid or self.headings)

    def to_json(self) -> dict:
        out: dict[str, Any] = {}
        if self.drill_last:
            out["drill_last"] = list(self.drill_last)
        if self.forbid:
            out["forbid"] = {r: sorted(h) for r, h in self.forbid.items()}
        if self.headings:
            out["headings"] = {t: list(h) for t, h in self.headings.items()}
        return out


@dataclass(frozen=True)
class Instance:
    """A bench: geofence, obstacles, targets, rigs, rig models, settings and rules."""

    name: str
    geofence: tuple[tuple[float, float], ...]
    targets: tuple[Target, ...]
    rigs: tuple[Rig, ...]
    models: Mapping[str, RigModel]
    settings: Settings = Settings()
    rules: Rules = Rules()
    obstacles: tuple[tuple[tuple[float, float], ...], ...] = ()
    description: str = ""
    source: str = ""  #: the file it was loaded from ("" when built in code)
    #: mine-grid coordinates (m) of the local point (0, 0): mine x = x + origin[0]; None when the
    #: instance is in the mine grid itself (or the origin is not known)
    origin: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "models", _frozen_map(self.models))
        object.__setattr__(self, "_target_index", {t.id: k for k, t in enumerate(self.targets)})
        object.__setattr__(self, "_rig_index", {r.id: k for k, r in enumerate(self.rigs)})

    # -- look-ups --------------------------------------------------------------------
    def target(self, target_id: str) -> Target:
        return self.targets[self._target_index[target_id]]  # type: ignore[attr-defined]

    def target_index(self, target_id: str) -> int:
        return self._target_index[target_id]  # type: ignore[attr-defined]

    def rig(self, rig_id: str) -> Rig:
        return self.rigs[self._rig_index[rig_id]]  # type: ignore[attr-defined]

    def model_of(self, rig_id: str) -> RigModel:
        """The rig model of rig ``rig_id``."""
        return self.models[self.rig(rig_id).model]

    def drill_time(self, target_id: str, model: RigModel) -> float:
        """Nominal drilling time (s) of a hole for a rig model (``drill_s`` wins)."""
        t = self.target(target_id)
        return t.drill_s if t.drill_s is not None else model.drill_time(t.depth, t.diameter_mm)

    def dwell_time(self, target_id: str, model: RigModel) -> float:
        """Nominal level + drill + de-level time (s) at a hole."""
        return model.level_s + self.drill_time(target_id, model) + model.delevel_s

    def allowed_headings_deg(self, target_id: str) -> tuple[float, ...]:
        """Grid headings (deg) allowed at a hole, after the heading rules."""
        rule = self.rules.headings.get(target_id)
        grid = self.settings.heading_grid_deg()
        if rule is None:
            return grid
        return tuple(h for h in grid if any(angle_diff_deg(h, r) <= HEADING_TOL_DEG for r in rule))

    def may_drill(self, rig_id: str, target_id: str) -> bool:
        return target_id not in self.rules.forbid.get(rig_id, frozenset())

    def geofence_polygon(self) -> Polygon:
        return Polygon(self.geofence)

    def obstacle_polygons(self) -> list[Polygon]:
        return [Polygon(o) for o in self.obstacles]

    # -- output ----------------------------------------------------------------------
    def to_json(self, *, embed_models: bool = True) -> dict:
        out: dict[str, Any] = {
            "format": INSTANCE_FORMAT,
            "name": self.name,
            "description": self.description,
        }
        if self.origin is not None:
            out["origin"] = {"x": self.origin[0], "y": self.origin[1]}
        out["geofence"] = [list(p) for p in self.geofence]
        if self.obstacles:
            out["obstacles"] = [[list(p) for p in o] for o in self.obstacles]
        out["targets"] = [t.to_json() for t in self.targets]
        out["rigs"] = [r.to_json() for r in self.rigs]
        if embed_models:
            out["models"] = {name: m.to_json() for name, m in self.models.items()}
        out["settings"] = self.settings.to_json()
        rules = self.rules.to_json()
        if rules:
            out["rules"] = rules
        return out
