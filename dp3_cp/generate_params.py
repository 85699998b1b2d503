"""The generator's parameters (``dp3 generate``): :class:`GeneratorParams`, read from JSON with every
problem named by its key (:func:`params_from_json`), and written into and read back from a bench's
description (:data:`PARAMS_MARKER`). The benches themselves are made by :mod:`dp3_cp.generate`.

Units: metres, degrees.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any, Mapping

from .errors import InputError, Problem
from .validate import Reader

PARAMS_MARKER = "dp3-generate parameters: "  #: precedes the JSON parameters in a description
PATTERNS = ("staggered", "square", "random")
_ROUND = 6  #: decimals kept on coordinates (m) and headings (deg)
#: sides (and corners) of the pattern-frame fence rectangle where rigs start or park: ``ends`` beyond the row
#: ends (+x, the open strip of the bundled benches), ``starts`` beyond the row starts (-x), ``first`` beside
#: row 1 (-y), ``last`` beside the last row (+y), and the four corners between them
SIDES = ("ends", "starts", "first", "last", "ends-first", "ends-last", "starts-first", "starts-last")
#: ways to make a bench infeasible on purpose: a hole forbidden to every rig, an obstacle on R1's park
#: pose, a hole walled in by obstacles (its footprint fits, but no rig can drive in)
INFEASIBLE_KINDS = ("forbidden_hole", "park_blocked", "walled_in")
AUTO_RULES = ("drill_last", "forbid", "headings")  #: kinds of seeded rules (auto_rules keys)
#: parameters of the general layout, recorded in a description only when they differ from their defaults
GENERAL_KEYS = ("min_spacing", "arc_radius", "fence_notches", "hole_clearance", "start_sides", "park_sides",
                "auto_rules", "infeasible", "decimals")


@dataclass(frozen=True)
class Margins:
    """Distance (m) from the outermost holes to the geofence on each side, in the pattern frame."""

    x_min: float = 16.0  #: beyond the row starts
    x_max: float = 40.0  #: beyond the row ends (the open strip where rigs start and park)
    y_min: float = 17.0  #: beyond row 1
    y_max: float = 17.0  #: beyond the last row


@dataclass(frozen=True)
class GeneratorParams:
    """Everything that defines a generated bench (lengths m, angles deg)."""

    name: str
    holes_per_row: tuple[int, ...]  #: one count per row
    spacing: float = 16.0  #: between holes along a row
    burden: float = 14.0  #: between rows
    pattern: str = "staggered"  #: "staggered" or "square"
    jitter: float = 0.0  #: each hole moves by at most this much along x and along y
    rotation_deg: float = 0.0  #: rotation of the whole bench about the origin, CCW
    margins: Margins = Margins()
    obstacles: tuple[tuple[tuple[float, float], ...], ...] = ()  #: polygons in the pattern frame
    rigs: int = 1
    models: tuple[str, ...] = ("pitviper-311",)  #: model names, cycled over the rigs
    depth: float = 15.0  #: hole depth
    subset_rows: tuple[int, ...] = ()  #: keep only these rows (1-based); empty keeps all
    subset_ids: tuple[str, ...] = ()  #: keep only these hole ids; empty keeps all
    seed: int = 0  #: seeds the jitter
    headings: int = 8  #: size of the heading grid
    rig_gap: float = 15.0  #: from the outermost hole (x_max side) to the near edge of rig footprints
    rig_clearance: float = 2.0  #: between rig footprints, and between them and the fence or obstacles
    start_heading_deg: float = 180.0  #: start heading in the pattern frame (180: facing the rows)
    park_heading_deg: float = 0.0  #: park heading in the pattern frame (0: facing away)
    rules: Mapping[str, Any] = field(default_factory=dict)  #: the instance's ``rules`` object, as JSON
    purpose: str = ""  #: one readable line: what the bench is for
    # --- the general layout (dp3_cp.generate_general); at their defaults the bench is laid out as above
    min_spacing: float = 0.0  #: random pattern: least distance between holes (0: min(spacing, burden))
    arc_radius: float = 0.0  #: rows bent along concentric arcs, row 1 on this radius (sign: bend side); 0 straight
    fence_notches: tuple[tuple[tuple[float, float], ...], ...] = ()  #: polygons cut out of the fence (pattern frame)
    hole_clearance: float = 0.0  #: holes closer than this to an obstacle or a notch are dropped
    start_sides: tuple[str, ...] = ()  #: per rig (cycled): side or corner of its start pose (see SIDES)
    park_sides: tuple[str, ...] = ()  #: per rig (cycled): side or corner of its park pose (empty: start_sides)
    auto_rules: Mapping[str, int] = field(default_factory=dict)  #: seeded rules: hole counts per rule kind
    infeasible: str = ""  #: made infeasible on purpose: one of INFEASIBLE_KINDS
    decimals: int = 6  #: decimals kept on coordinates (m) and headings (deg)

    @property
    def rows(self) -> int:
        return len(self.holes_per_row)

    def to_json(self) -> dict:
        d = asdict(self)
        d["holes_per_row"] = list(self.holes_per_row)
        d["obstacles"] = [[list(p) for p in o] for o in self.obstacles]
        d["models"] = list(self.models)
        d["subset_rows"] = list(self.subset_rows)
        d["subset_ids"] = list(self.subset_ids)
        d["rules"] = dict(self.rules)
        d["fence_notches"] = [[list(p) for p in o] for o in self.fence_notches]
        d["start_sides"] = list(self.start_sides)
        d["park_sides"] = list(self.park_sides)
        d["auto_rules"] = dict(self.auto_rules)
        # the general layout's keys are recorded only when used, so older benches keep their description
        for k in GENERAL_KEYS:
            if d[k] == _json_default(k):
                del d[k]
        return d


def _json_default(key: str) -> Any:
    f = GeneratorParams.__dataclass_fields__[key]
    v = f.default_factory() if callable(f.default_factory) else f.default  # type: ignore[misc]
    return list(v) if isinstance(v, tuple) else v


def uses_general_layout(p: GeneratorParams) -> bool:
    """Whether ``p`` needs the general layout (any of :data:`GENERAL_KEYS` set, or a random pattern)."""
    return p.pattern == "random" or any(_json_default(k) != (list(v) if isinstance(v := getattr(p, k), tuple)
                                                             else v) for k in GENERAL_KEYS)


def read_rings(r: Reader, o: dict, key: str) -> list[tuple[tuple[float, float], ...]]:
    """The polygons (vertex tuples, m) under ``key`` of a parameter object, each problem named with its path."""
    out = []
    for k, ob in enumerate(r.list(r.get(o, key, "", required=False), key) or []):
        pts = [r.point(p, f"{key}[{k}][{j}]") for j, p in enumerate(r.list(ob, f"{key}[{k}]") or [])]
        if len(pts) < 3:
            r.problem(f"{key}[{k}]", f"expected a polygon of at least 3 points, got {len(pts)}")
        elif all(p is not None for p in pts):
            out.append(tuple(pts))
    return out


def params_from_json(doc: Any, file: str = "parameters") -> GeneratorParams:
    """:class:`GeneratorParams` from a JSON object, every problem reported with its key."""
    r = Reader(file)
    o = r.object(doc, "(top level)")
    r.raise_if_problems()
    assert o is not None
    known = set(GeneratorParams.__dataclass_fields__)
    for k in o:
        if k not in known:
            r.problem(k, f"unknown parameter (expected one of {', '.join(sorted(known))})")
    d = GeneratorParams.__dataclass_fields__

    def num(key: str, *, minimum: float | None = None, positive: bool = False) -> float:
        v = r.number(r.get(o, key, "", required=False), key, d[key].default, minimum=minimum, positive=positive)
        return d[key].default if v is None else v

    name = r.string(r.get(o, "name", ""), "name", "") or ""
    hpr_raw = r.get(o, "holes_per_row", "")
    hpr: list[int] = []
    for k, v in enumerate(r.list(hpr_raw, "holes_per_row") or []):
        n = r.integer(v, f"holes_per_row[{k}]", minimum=1)
        if n is not None:
            hpr.append(n)
    if isinstance(hpr_raw, list) and not hpr_raw:
        r.problem("holes_per_row", "expected at least one row")
    pattern = r.string(r.get(o, "pattern", "", required=False), "pattern", "staggered")
    if pattern not in PATTERNS:
        r.problem("pattern", f"expected one of {', '.join(PATTERNS)}, got {json.dumps(pattern)}")
    m_raw = r.object(r.get(o, "margins", "", required=False), "margins") or {}
    mvals = {}
    for side in ("x_min", "x_max", "y_min", "y_max"):
        v = r.number(r.get(m_raw, side, "margins", required=False), f"margins.{side}",
                     getattr(Margins(), side), minimum=0.0)
        mvals[side] = getattr(Margins(), side) if v is None else v
    for k in m_raw:
        if k not in mvals:
            r.problem(f"margins.{k}", "unknown side (expected x_min, x_max, y_min, y_max)")
    obstacles = read_rings(r, o, "obstacles")
    models = [r.string(v, f"models[{k}]") for k, v in
              enumerate(r.list(r.get(o, "models", "", required=False), "models") or ["pitviper-311"])]
    if not models:
        r.problem("models", "expected at least one model name")
    rows_sub = [r.integer(v, f"subset_rows[{k}]", minimum=1) for k, v in
                enumerate(r.list(r.get(o, "subset_rows", "", required=False), "subset_rows") or [])]
    ids_sub = [r.string(v, f"subset_ids[{k}]") for k, v in
               enumerate(r.list(r.get(o, "subset_ids", "", required=False), "subset_ids") or [])]
    rules = r.object(r.get(o, "rules", "", required=False), "rules") or {}
    rigs = r.integer(r.get(o, "rigs", "", required=False), "rigs", 1, minimum=1)
    seed = r.integer(r.get(o, "seed", "", required=False), "seed", 0)
    headings = r.integer(r.get(o, "headings", "", required=False), "headings", 8, minimum=1)
    purpose = r.string(r.get(o, "purpose", "", required=False), "purpose", "") or ""
    params = dict(
        spacing=num("spacing", positive=True), burden=num("burden", positive=True),
        jitter=num("jitter", minimum=0.0), rotation_deg=num("rotation_deg"), depth=num("depth", positive=True),
        rig_gap=num("rig_gap", minimum=0.0), rig_clearance=num("rig_clearance", minimum=0.0),
        start_heading_deg=num("start_heading_deg"), park_heading_deg=num("park_heading_deg"))
    from .generate_general import general_from_json
    general = general_from_json(r, o, num)
    r.raise_if_problems()
    return GeneratorParams(
        name=name, holes_per_row=tuple(hpr), pattern=pattern or "staggered", margins=Margins(**mvals),
        obstacles=tuple(obstacles), rigs=rigs or 1, models=tuple(m for m in models if m),
        subset_rows=tuple(v for v in rows_sub if v), subset_ids=tuple(v for v in ids_sub if v), seed=seed or 0,
        headings=headings or 8, rules=rules, purpose=purpose, **params, **general)


def params_from_description(description: str, file: str = "description") -> GeneratorParams:
    """The generator parameters recorded in a bench's ``description``."""
    if PARAMS_MARKER not in description:
        raise InputError(Problem(file, "description", f"expected generator parameters after "
                                                      f"{json.dumps(PARAMS_MARKER.strip())}; this bench was "
                                                      f"not made by dp3 generate"))
    text = description.split(PARAMS_MARKER, 1)[1]
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(Problem(file, "description", f"generator parameters are not valid JSON: {exc.msg}"))
    return params_from_json(doc, file)


def _fail(key: str, message: str) -> InputError:
    return InputError(Problem("parameters", key, message))
