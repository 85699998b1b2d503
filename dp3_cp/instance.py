"""Reading and writing the ``dp3-rig/1`` and ``dp3-instance/1`` formats of FORMATS.md: loading
validates everything and raises one :class:`~dp3_cp.errors.InputError` listing every problem with
its key path. The records themselves are :mod:`dp3_cp.records`' (imported here too, so that
``from dp3_cp.instance import Instance, load_instance`` keeps working).

Units: metres, seconds. Headings are degrees in files and radians in code (``Pose.heading``).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import shapely
from shapely.geometry import Polygon
from shapely.validation import explain_validity

from .records import (  # noqa: F401 (re-exported)
    DRILL_RATE_KEYS, INSTANCE_FORMAT, INSTANCE_KEYS, ORIGIN_KEYS, POSE_KEYS, RIG_ENTRY_KEYS,
    RIG_FORMAT, RIG_KEYS, RULES_KEYS, SETTINGS_KEYS, TARGET_KEYS, Instance, Pose, Rig, RigModel, Rules, Settings,
    Target, _frozen_map, angle_diff_deg, wrap_deg)
from .validate import Reader, describe, key_path, read_json, write_json

# ---------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------

def models_search_path(instance_file: str | Path | None = None) -> list[Path]:
    """Where ``models/<name>.json`` is looked for, in order.

    ``$DP3_MODELS`` (a ``os.pathsep``-separated list), the ``models/`` beside the
    instance file's folder, ``./models``, and the repository's ``models/``.
    """
    dirs: list[Path] = []
    env = os.environ.get("DP3_MODELS")
    if env:
        dirs += [Path(p) for p in env.split(os.pathsep) if p]
    if instance_file is not None:
        here = Path(instance_file).resolve().parent
        dirs += [here / "models", here.parent / "models"]
    dirs.append(Path.cwd() / "models")
    dirs.append(Path(__file__).resolve().parent.parent / "models")
    seen: list[Path] = []
    for d in dirs:
        if d not in seen:
            seen.append(d)
    return seen


def parse_rig_model(doc: Any, reader: Reader, path: str = "", *, name_hint: str | None = None) -> RigModel | None:
    """A :class:`RigModel` from a parsed ``dp3-rig/1`` object, recording problems in ``reader``."""
    obj = reader.object(doc, path or "(top level)")
    if obj is None:
        return None
    reader.known(obj, path, RIG_KEYS)
    tag = reader.get(obj, "format", path)
    if reader.present(tag) and tag != RIG_FORMAT:
        reader.problem(key_path(path, "format"), f"expected {json.dumps(RIG_FORMAT)}, got {describe(tag)}")
    name = reader.string(reader.get(obj, "name", path, required=name_hint is None), key_path(path, "name"), name_hint)

    def num(key: str, *, positive: bool = True, default: float | None = None) -> float | None:
        required = default is None
        v = reader.get(obj, key, path, required=required)
        if positive:
            return reader.number(v, key_path(path, key), default, positive=True)
        return reader.number(v, key_path(path, key), default, minimum=0.0)

    length = num("length")
    width = num("width")
    bit_to_front = num("bit_to_front", positive=False)
    min_turn_radius = num("min_turn_radius")
    max_speed = num("max_speed")
    reverse_speed = num("reverse_speed", default=max_speed if max_speed is not None else 1.0)
    gear_change_s = num("gear_change_s", positive=False)
    level_s = num("level_s", positive=False)
    delevel_s = num("delevel_s", positive=False)
    drill_rate = num("drill_rate")
    pile_radius = num("pile_radius", positive=False)
    source = reader.string(reader.get(obj, "source", path, required=False), key_path(path, "source"), "")
    rates = _parse_drill_rates(reader, reader.get(obj, "drill_rates", path, required=False),
                               key_path(path, "drill_rates"))
    if length is not None and bit_to_front is not None and bit_to_front > length:
        reader.problem(key_path(path, "bit_to_front"), f"expected at most length ({length:g}), got {bit_to_front:g}")
    values = (name, length, width, bit_to_front, min_turn_radius, max_speed, reverse_speed,
              gear_change_s, level_s, delevel_s, drill_rate, pile_radius)
    if any(v is None for v in values):
        return None
    return RigModel(*values, source=source or "", drill_rates=rates)  # type: ignore[arg-type]


def _parse_drill_rates(reader: Reader, value: Any, path: str) -> tuple[tuple[float, float], ...]:
    """``[{"diameter_mm": d, "drill_rate": r}, ...]`` -> ((d, r), ...) sorted by diameter."""
    out: dict[float, float] = {}
    for k, item in enumerate(reader.list(value, path) or []):
        p = key_path(path, k)
        o = reader.object(item, p)
        if o is None:
            continue
        reader.known(o, p, DRILL_RATE_KEYS)
        d = reader.number(reader.get(o, "diameter_mm", p), key_path(p, "diameter_mm"), positive=True)
        r = reader.number(reader.get(o, "drill_rate", p), key_path(p, "drill_rate"), positive=True)
        if d is not None and d in out:
            reader.problem(key_path(p, "diameter_mm"), f"duplicate diameter {d:g} mm")
        elif d is not None and r is not None:
            out[d] = r
    return tuple(sorted(out.items()))


def load_rig_model(path: str | Path) -> RigModel:
    """Load a ``dp3-rig/1`` file."""
    reader = Reader(str(path))
    model = parse_rig_model(read_json(path), reader)
    reader.raise_if_problems()
    assert model is not None
    return model


def _parse_pose(reader: Reader, obj: Any, path: str) -> Pose | None:
    o = reader.object(obj, path)
    if o is None:
        return None
    reader.known(o, path, POSE_KEYS)
    x = reader.number(reader.get(o, "x", path), key_path(path, "x"))
    y = reader.number(reader.get(o, "y", path), key_path(path, "y"))
    h = reader.number(reader.get(o, "heading_deg", path), key_path(path, "heading_deg"))
    if x is None or y is None or h is None:
        return None
    return Pose.from_deg(x, y, h)


def _parse_ring(reader: Reader, value: Any, path: str, what: str) -> tuple[tuple[float, float], ...] | None:
    pts_raw = reader.list(value, path)
    if pts_raw is None:
        return None
    pts = [reader.point(p, key_path(path, k)) for k, p in enumerate(pts_raw)]
    if any(p is None for p in pts):
        return None
    ring: list[tuple[float, float]] = []
    for p in pts:  # drop repeated consecutive points and the closing point of a closed ring
        if p is not None and (not ring or p != ring[-1]):
            ring.append(p)
    while len(ring) > 1 and ring[0] == ring[-1]:
        ring.pop()
    if len(ring) < 3:
        reader.problem(path, f"expected a {what} of at least 3 points, got {len(ring)}")
        return None
    poly = Polygon(ring)
    if not poly.is_valid or not shapely.is_simple(poly.exterior):
        reader.problem(path, f"expected a simple {what} (no self-intersection), got one that is not: "
                             f"{explain_validity(poly)}")
        return None
    if poly.area <= 0:
        reader.problem(path, f"expected a {what} with positive area")
        return None
    return tuple(ring)


def parse_instance(doc: Any, file: str, *, instance_file: str | Path | None = None) -> Instance:
    """An :class:`Instance` from a parsed ``dp3-instance/1`` document (``file`` names it in errors)."""
    r = Reader(file)
    top = r.object(doc, "(top level)")
    if top is None:
        r.raise_if_problems()
    assert top is not None
    r.known(top, "", INSTANCE_KEYS)
    r.format_tag(top, INSTANCE_FORMAT)
    name = r.string(r.get(top, "name", ""), "name", "")
    description = r.string(r.get(top, "description", "", required=False), "description", "")
    origin = _parse_origin(r, r.get(top, "origin", "", required=False))

    geofence = _parse_ring(r, r.get(top, "geofence", ""), "geofence", "geofence polygon")
    obstacles: list[tuple[tuple[float, float], ...]] = []
    obs_raw = r.list(r.get(top, "obstacles", "", required=False), "obstacles") or []
    for k, o in enumerate(obs_raw):
        ring = _parse_ring(r, o, f"obstacles[{k}]", "obstacle polygon")
        if ring is not None:
            obstacles.append(ring)

    # settings first: default depth and heading grid
    s_raw = r.object(r.get(top, "settings", "", required=False), "settings") or {}
    r.known(s_raw, "settings", SETTINGS_KEYS)
    n_head = r.integer(r.get(s_raw, "headings", "settings", required=False), "settings.headings", 8, minimum=1)
    offset = r.number(r.get(s_raw, "heading_offset_deg", "settings", required=False),
                      "settings.heading_offset_deg", 0.0)
    default_depth = r.number(r.get(s_raw, "default_depth", "settings", required=False),
                             "settings.default_depth", 15.0, positive=True)
    settings = Settings(n_head or 8, offset if offset is not None else 0.0, default_depth or 15.0)

    targets: list[Target] = []
    seen_t: dict[str, int] = {}
    for k, t in enumerate(r.list(r.get(top, "targets", ""), "targets") or []):
        p = f"targets[{k}]"
        o = r.object(t, p)
        if o is None:
            continue
        r.known(o, p, TARGET_KEYS)
        tid = r.string(r.get(o, "id", p), key_path(p, "id"))
        x = r.number(r.get(o, "x", p), key_path(p, "x"))
        y = r.number(r.get(o, "y", p), key_path(p, "y"))
        depth = r.number(r.get(o, "depth", p, required=False), key_path(p, "depth"), settings.default_depth,
                         minimum=0.0)
        drill_s = r.number(r.get(o, "drill_s", p, required=False), key_path(p, "drill_s"), None, minimum=0.0)
        extra = _parse_target_facts(r, o, p)
        if tid is not None and tid in seen_t:
            r.problem(key_path(p, "id"), f"duplicate target id {json.dumps(tid)} (also targets[{seen_t[tid]}])")
            continue
        if tid is not None:
            seen_t[tid] = k
        if None not in (tid, x, y, depth):
            targets.append(Target(tid, x, y, depth, drill_s, **extra))  # type: ignore[arg-type]
    if not r.problems and not targets:
        r.problem("targets", "expected at least one target")

    # models: inline first, then files
    models: dict[str, RigModel] = {}
    m_raw = r.object(r.get(top, "models", "", required=False), "models") or {}
    for mname, mdoc in m_raw.items():
        m = parse_rig_model(mdoc, r, f"models.{mname}", name_hint=mname)
        if m is not None:
            models[mname] = m

    rigs: list[Rig] = []
    seen_r: dict[str, int] = {}
    rigs_raw = r.list(r.get(top, "rigs", ""), "rigs") or []
    for k, rg in enumerate(rigs_raw):
        p = f"rigs[{k}]"
        o = r.object(rg, p)
        if o is None:
            continue
        r.known(o, p, RIG_ENTRY_KEYS)
        rid = r.string(r.get(o, "id", p), key_path(p, "id"))
        model = r.string(r.get(o, "model", p), key_path(p, "model"))
        start = _parse_pose(r, r.get(o, "start", p), key_path(p, "start"))
        park = _parse_pose(r, r.get(o, "park", p), key_path(p, "park"))
        if rid is not None and rid in seen_r:
            r.problem(key_path(p, "id"), f"duplicate rig id {json.dumps(rid)} (also rigs[{seen_r[rid]}])")
            continue
        if rid is not None:
            seen_r[rid] = k
        if model is not None and model not in models and model not in m_raw:
            found = _find_model_file(model, instance_file)
            if found is None:
                dirs = ", ".join(str(d) for d in models_search_path(instance_file))
                r.problem(key_path(p, "model"), f"unknown model {json.dumps(model)}: not in 'models' and no "
                                                f"{model}.json in {dirs}")
            else:
                sub = Reader(str(found))
                m = parse_rig_model(read_json(found), sub)
                r.problems.extend(sub.problems)
                if m is not None:
                    models[model] = m
        if None not in (rid, model, start, park) and model in models:
            rigs.append(Rig(rid, model, start, park))  # type: ignore[arg-type]
    if not rigs_raw and isinstance(rigs_raw, list) and r.present(r.get(top, "rigs", "", required=False)):
        r.problem("rigs", "expected at least one rig")

    rules = _parse_rules(r, r.get(top, "rules", "", required=False), settings, set(seen_t), set(seen_r))
    r.raise_if_problems()
    assert geofence is not None
    return Instance(name=name or "", geofence=geofence, targets=tuple(targets), rigs=tuple(rigs),
                    models=models, settings=settings, rules=rules, obstacles=tuple(obstacles),
                    description=description or "", source=file, origin=origin)


def _parse_origin(r: Reader, value: Any) -> tuple[float, float] | None:
    """The optional ``origin`` object ``{"x": m, "y": m}`` (mine grid of the local (0, 0))."""
    o = r.object(value, "origin")
    if o is None:
        return None
    r.known(o, "origin", ORIGIN_KEYS)
    x = r.number(r.get(o, "x", "origin"), "origin.x")
    y = r.number(r.get(o, "y", "origin"), "origin.y")
    return None if x is None or y is None else (x, y)


def _parse_target_facts(r: Reader, o: dict, p: str) -> dict[str, Any]:
    """The optional drill-plan facts of a target (diameter, type, status, elevation, dip, bearing)."""
    def opt(key: str) -> Any:
        return r.get(o, key, p, required=False)

    out: dict[str, Any] = {
        "diameter_mm": r.number(opt("diameter_mm"), key_path(p, "diameter_mm"), None, positive=True),
        "type": r.string(opt("type"), key_path(p, "type")),
        "status": r.string(opt("status"), key_path(p, "status")),
        "elevation": r.number(opt("elevation"), key_path(p, "elevation"), None),
        "dip_deg": r.number(opt("dip_deg"), key_path(p, "dip_deg"), None, minimum=0.0),
        "bearing_deg": r.number(opt("bearing_deg"), key_path(p, "bearing_deg"), None, minimum=0.0),
    }
    if out["dip_deg"] is not None and out["dip_deg"] > 90.0:
        r.problem(key_path(p, "dip_deg"), f"expected a dip in [0, 90] degrees below horizontal, got {out['dip_deg']:g}")
        out["dip_deg"] = None
    if out["bearing_deg"] is not None and out["bearing_deg"] >= 360.0:
        r.problem(key_path(p, "bearing_deg"), f"expected a bearing in [0, 360) degrees, got {out['bearing_deg']:g}")
        out["bearing_deg"] = None
    return out


def _find_model_file(name: str, instance_file: str | Path | None) -> Path | None:
    for d in models_search_path(instance_file):
        f = d / f"{name}.json"
        if f.is_file():
            return f
    return None


def _parse_rules(r: Reader, value: Any, settings: Settings, target_ids: set[str], rig_ids: set[str]) -> Rules:
    o = r.object(value, "rules")
    if o is None:
        return Rules()
    r.known(o, "rules", RULES_KEYS)
    drill_last: list[str] = []
    for k, tid in enumerate(r.list(r.get(o, "drill_last", "rules", required=False), "rules.drill_last") or []):
        s = r.string(tid, f"rules.drill_last[{k}]")
        if s is not None and s not in target_ids:
            r.problem(f"rules.drill_last[{k}]", f"unknown target {json.dumps(s)}")
        elif s is not None:
            drill_last.append(s)
    forbid: dict[str, frozenset[str]] = {}
    f_raw = r.object(r.get(o, "forbid", "rules", required=False), "rules.forbid") or {}
    for rid, holes in f_raw.items():
        p = f"rules.forbid.{rid}"
        if rid not in rig_ids:
            r.problem(p, f"unknown rig {json.dumps(rid)}")
        ids: set[str] = set()
        for k, tid in enumerate(r.list(holes, p) or []):
            s = r.string(tid, f"{p}[{k}]")
            if s is not None and s not in target_ids:
                r.problem(f"{p}[{k}]", f"unknown target {json.dumps(s)}")
            elif s is not None:
                ids.add(s)
        forbid[rid] = frozenset(ids)
    headings: dict[str, tuple[float, ...]] = {}
    h_raw = r.object(r.get(o, "headings", "rules", required=False), "rules.headings") or {}
    grid = settings.heading_grid_deg()
    for tid, hs in h_raw.items():
        p = f"rules.headings.{tid}"
        if tid not in target_ids:
            r.problem(p, f"unknown target {json.dumps(tid)}")
        vals: list[float] = []
        for k, h in enumerate(r.list(hs, p) or []):
            v = r.number(h, f"{p}[{k}]")
            if v is None:
                continue
            if settings.grid_index(v) is None:
                r.problem(f"{p}[{k}]", f"expected a heading on the grid ({', '.join(f'{g:g}' for g in grid)}), "
                                       f"got {v:g}")
            else:
                vals.append(v)
        if isinstance(hs, list) and not hs:
            r.problem(p, "expected at least one heading")
        headings[tid] = tuple(vals)
    return Rules(tuple(drill_last), _frozen_map(forbid), _frozen_map(headings))


def load_instance(path: str | Path) -> Instance:
    """Load and validate a ``dp3-instance/1`` file."""
    return parse_instance(read_json(path), str(path), instance_file=path)


def save_instance(instance: Instance, path: str | Path, *, overwrite: bool = False, embed_models: bool = True) -> None:
    """Write an instance as ``dp3-instance/1``."""
    write_json(instance.to_json(embed_models=embed_models), path, overwrite=overwrite)


def save_rig_model(model: RigModel, path: str | Path, *, overwrite: bool = False) -> None:
    write_json(model.to_json(), path, overwrite=overwrite)

