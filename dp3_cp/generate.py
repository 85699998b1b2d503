"""Bench generator: drill patterns with a geofence, obstacles and rigs (``dp3 generate``).

A pattern is laid out in its own frame first: rows run along +x, row ``k``
(0-based) lies at ``y = k * burden``, holes in a row are ``spacing`` apart, and
in a staggered pattern the odd rows are shifted by ``spacing / 2``. Then, in
that frame: seeded jitter moves every hole by at most ``jitter`` m per axis; a
subset of rows or ids may be kept; holes inside obstacles are dropped; the
geofence is the rectangle at the given margins (m) from the outermost holes on
each side (``x_min`` is the row starts, ``x_max`` the row ends, ``y_min`` the
side of row 1, ``y_max`` the side of the last row); rigs get start and park
poses in the open strip beyond the row ends (``x_max`` side), their footprints
inside the fence, apart from each other, clear of obstacles and of every
hole's pile. Finally the whole bench is rotated by ``rotation_deg`` about the
origin (the first hole of row 1 before jitter), and the heading grid is
rotated with it so that the headings along the rows stay on the grid.

Every bench records its parameters in its ``description`` (after
:data:`PARAMS_MARKER`, as JSON), so :func:`regenerate` rebuilds it exactly.
Coordinates are rounded to 1e-6 m so the files do not depend on the last bit
of a platform's trigonometry. The rig footprints come from
:func:`dp3_cp.geometry.footprint_polygons` and the rig models from their data
files, never from constants here. The parameters and their reading are
:mod:`dp3_cp.generate_params`'.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import shapely
from shapely.geometry import Polygon

from .errors import InputError, Problem
from .geometry import footprint_polygons
from .instance import (Instance, Pose, Rig, RigModel, Settings, Target, _find_model_file, load_rig_model,
                       parse_instance, wrap_deg)
from .generate_params import (  # noqa: F401 (re-exported: dp3_cp.generate keeps its names)
    AUTO_RULES, GENERAL_KEYS, INFEASIBLE_KINDS, PARAMS_MARKER, PATTERNS, SIDES, GeneratorParams, Margins, _fail,
    params_from_description, params_from_json, uses_general_layout)
from .validate import write_json


# ---------------------------------------------------------------------------------------
# Generation
# ---------------------------------------------------------------------------------------

def resolve_models(names: tuple[str, ...], base: str | Path | None = None) -> dict[str, RigModel]:
    """Rig models by name from ``models/<name>.json`` (the loader's search path)."""
    out: dict[str, RigModel] = {}
    for k, name in enumerate(names):
        if name in out:
            continue
        f = _find_model_file(name, base)
        if f is None:
            raise InputError(Problem("parameters", f"models[{k}]", f"unknown model {json.dumps(name)}: no "
                                                                    f"{name}.json found in the models folders"))
        out[name] = load_rig_model(f)
    return out


def _pattern_holes(p: GeneratorParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hole positions (m, pattern frame, before jitter) and their 0-based row index."""
    xs, ys, rows = [], [], []
    for k, n in enumerate(p.holes_per_row):
        offset = p.spacing / 2.0 if (p.pattern == "staggered" and k % 2 == 1) else 0.0
        xs.append(offset + p.spacing * np.arange(n))
        ys.append(np.full(n, k * p.burden))
        rows.append(np.full(n, k))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(rows)


def _rig_poses(p: GeneratorParams, models: list[RigModel], hx: np.ndarray, hy: np.ndarray, hrow: np.ndarray,
               fence: tuple[float, float, float, float], obstacles: list[Polygon]) -> list[tuple[Pose, Pose]]:
    """Start and park poses (pattern frame) in the open strip beyond the row ends.

    Slots are laid out across the strip, ``rig_clearance`` apart; rig k takes the
    free slots nearest to the middle of its share of the rows (the rows are split
    into contiguous blocks, one per rig, in order), first for its start, then its park.
    """
    fx0, fy0, fx1, fy1 = fence
    c = p.rig_clearance
    near_x = float(hx.max()) + p.rig_gap
    # bounding boxes of the footprints of a bit at the origin, for the start and the park headings
    heads = np.radians([p.start_heading_deg, p.park_heading_deg])
    boxes = []
    for m in models:
        polys = footprint_polygons(np.zeros(2), np.zeros(2), heads, m)
        boxes.append(shapely.bounds(polys))  # (2, 4)
    boxes_a = np.array(boxes)  # (rigs, 2, 4)
    depth_x = float((boxes_a[..., 2] - boxes_a[..., 0]).max())
    height = float((boxes_a[..., 3] - boxes_a[..., 1]).max())
    if near_x + depth_x > fx1 - c + 1e-9:
        raise _fail("margins.x_max", f"the open strip beyond the row ends is too short for the rigs: need "
                                      f"rig_gap + footprint + rig_clearance = {p.rig_gap + depth_x + c:.2f} m, "
                                      f"got {p.margins.x_max:.2f} m")
    pitch = height + c
    lo, hi = fy0 + c + height / 2.0, fy1 - c - height / 2.0
    n_slots = int(math.floor((hi - lo) / pitch + 1e-9)) + 1 if hi >= lo else 0
    if n_slots < 2 * p.rigs:
        raise _fail("rigs", f"{p.rigs} rigs need {2 * p.rigs} start/park slots of {pitch:.2f} m across the "
                            f"open strip; only {n_slots} fit between the fence lines (widen margins.y_min/y_max "
                            f"or add rows)")
    spare = (hi - lo) - (n_slots - 1) * pitch
    slot_y = lo + spare / 2.0 + pitch * np.arange(n_slots)
    # drop slots whose footprint band meets an obstacle or a pile
    band = shapely.box(near_x - c, slot_y - height / 2.0 - c, near_x + depth_x + c, slot_y + height / 2.0 + c)
    free = np.ones(n_slots, dtype=bool)
    if obstacles:
        free &= ~shapely.intersects(band[:, None], np.array(obstacles)[None, :]).any(axis=1)
    row_ids = np.unique(hrow)
    blocks = np.array_split(row_ids, p.rigs)
    row_y = {int(r): float(hy[hrow == r].mean()) for r in row_ids}
    out: list[tuple[Pose, Pose]] = []
    for k in range(p.rigs):
        block = blocks[k] if len(blocks[k]) else row_ids[-1:]
        target_y = float(np.mean([row_y[int(r)] for r in block]))
        box = boxes_a[k]
        poses = []
        for j, h in enumerate(heads):
            cand = np.flatnonzero(free)
            if not len(cand):
                raise _fail("rigs", f"no free start/park slot left for rig R{k + 1} (obstacles in the open strip?)")
            s = cand[np.argmin(np.abs(slot_y[cand] - target_y))]
            free[s] = False
            bx0, by0, _, by1 = box[j]
            x = near_x - bx0
            y = slot_y[s] - (by0 + by1) / 2.0
            poses.append(Pose(float(x), float(y), float(h)))
        out.append((poses[0], poses[1]))
    return out


def generate(params: GeneratorParams, models: Mapping[str, RigModel] | None = None) -> Instance:
    """Build the bench described by ``params`` (models by name from ``models/`` unless given)."""
    p = params
    if not p.holes_per_row:
        raise _fail("holes_per_row", "expected at least one row")
    if p.pattern not in PATTERNS:
        raise _fail("pattern", f"expected one of {', '.join(PATTERNS)}, got {json.dumps(p.pattern)}")
    names = tuple(p.models) or ("pitviper-311",)
    model_map = dict(models) if models is not None else resolve_models(names)
    for k, nm in enumerate(names):
        if nm not in model_map:
            raise _fail(f"models[{k}]", f"unknown model {json.dumps(nm)}")
    if uses_general_layout(p):
        from .generate_general import generate_general
        return generate_general(p, model_map)
    rig_models = [model_map[names[k % len(names)]] for k in range(p.rigs)]

    hx, hy, hrow, ids = lattice_holes(p)
    obstacles = obstacle_polygons(p.obstacles, "obstacles")
    keep = np.ones(len(hx), dtype=bool)
    if obstacles:
        inside = shapely.intersects(np.array(obstacles)[:, None], shapely.points(hx, hy)[None, :]).any(axis=0)
        keep &= ~inside
    if not keep.any():
        raise _fail("subset_rows", "no hole is left after the subset and the obstacles")
    hx, hy, hrow, ids = hx[keep], hy[keep], hrow[keep], ids[keep]

    m = p.margins
    fence = (float(hx.min()) - m.x_min, float(hy.min()) - m.y_min, float(hx.max()) + m.x_max,
             float(hy.max()) + m.y_max)
    fence_pts = np.array([[fence[0], fence[1]], [fence[2], fence[1]], [fence[2], fence[3]], [fence[0], fence[3]]])
    poses = _rig_poses(p, rig_models, hx, hy, hrow, fence, obstacles)
    doc = bench_doc(p, model_map, ids, hx, hy, fence_pts, [np.array(o, dtype=float) for o in p.obstacles], poses,
                    len(np.unique(hrow)))
    # the loader validates the result (rules naming unknown holes, a bad geofence, ...)
    return parse_instance(doc, f"{p.name or 'generated'} (generated)")


def lattice_holes(p: GeneratorParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Hole positions (m, pattern frame, jittered), 0-based rows and ids, after the subsets."""
    hx, hy, hrow = _pattern_holes(p)
    width = max(3, len(str(len(hx))))
    ids = np.array([f"T{k + 1:0{width}d}" for k in range(len(hx))])
    if p.jitter > 0:
        rng = np.random.default_rng(p.seed)
        hx = hx + rng.uniform(-p.jitter, p.jitter, len(hx))
        hy = hy + rng.uniform(-p.jitter, p.jitter, len(hy))
    keep = np.ones(len(hx), dtype=bool)
    if p.subset_rows:
        bad = [r for r in p.subset_rows if r > p.rows]
        if bad:
            raise _fail("subset_rows", f"rows {bad} do not exist (the pattern has {p.rows} rows)")
        keep &= np.isin(hrow, np.array(p.subset_rows) - 1)
    if p.subset_ids:
        unknown = sorted(set(p.subset_ids) - set(ids.tolist()))
        if unknown:
            raise _fail("subset_ids", f"unknown hole ids {unknown}")
        keep &= np.isin(ids, np.array(p.subset_ids))
    return hx[keep], hy[keep], hrow[keep], ids[keep]


def obstacle_polygons(rings: tuple[tuple[tuple[float, float], ...], ...], key: str) -> list[Polygon]:
    """Shapely polygons of parameter rings, each checked to be simple with positive area."""
    out = [Polygon(o) for o in rings]
    for k, ob in enumerate(out):
        if not ob.is_valid or ob.area <= 0:
            raise _fail(f"{key}[{k}]", "expected a simple polygon with positive area")
    return out


def bench_doc(p: GeneratorParams, model_map: Mapping[str, RigModel], ids: np.ndarray, hx: np.ndarray,
              hy: np.ndarray, fence_pts: np.ndarray, obstacles: list[np.ndarray], poses: list[tuple[Pose, Pose]],
              n_rows: int, rules: Mapping[str, Any] | None = None) -> dict:
    """The instance document: everything (pattern frame, m) rotated by ``rotation_deg`` about the origin and
    rounded to ``decimals``; ``rules`` (default ``p.rules``) as given."""
    names = tuple(p.models) or ("pitviper-311",)
    a = math.radians(p.rotation_deg)
    ca, sa = math.cos(a), math.sin(a)
    nd = p.decimals

    def rot(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.round(ca * x - sa * y, nd) + 0.0, np.round(sa * x + ca * y, nd) + 0.0

    tx, ty = rot(hx, hy)
    gx, gy = rot(fence_pts[:, 0], fence_pts[:, 1])
    obs_out = []
    for arr in obstacles:
        ox, oy = rot(arr[:, 0], arr[:, 1])
        obs_out.append(tuple(zip(ox.tolist(), oy.tolist())))

    def rot_pose(q: Pose) -> Pose:
        x, y = rot(np.array([q.x]), np.array([q.y]))
        h = round(wrap_deg(math.degrees(q.heading) + p.rotation_deg), nd)
        return Pose.from_deg(float(x[0]), float(y[0]), h)

    targets = tuple(Target(str(i), float(x), float(y), float(p.depth)) for i, x, y in zip(ids, tx, ty))
    rigs = tuple(Rig(f"R{k + 1}", names[k % len(names)], rot_pose(s), rot_pose(q))
                 for k, (s, q) in enumerate(poses))
    step = 360.0 / p.headings
    settings = Settings(p.headings, round(math.fmod(wrap_deg(p.rotation_deg), step), nd), float(p.depth))
    doc = {
        "format": "dp3-instance/1", "name": p.name,
        "description": describe_bench(p, len(targets), n_rows),
        "geofence": [[float(x), float(y)] for x, y in zip(gx, gy)],
        "targets": [t.to_json() for t in targets],
        "rigs": [r.to_json() for r in rigs],
        "models": {n: mm.to_json() for n, mm in model_map.items() if n in names},
        "settings": settings.to_json(),
    }
    if obs_out:
        doc["obstacles"] = [[list(pt) for pt in o] for o in obs_out]
    rules = p.rules if rules is None else rules
    if rules:
        doc["rules"] = dict(rules)
    return doc


def describe_bench(p: GeneratorParams, n_holes: int, n_rows: int) -> str:
    """The description of a generated bench: a readable line, then the exact parameters."""
    m = p.margins
    model_txt = ", ".join(dict.fromkeys(p.models))
    def plural(n: int, word: str) -> str:
        return f"{n} {word}{'s' if n != 1 else ''}"

    extras = "".join([f", jitter {p.jitter:g} m" if p.jitter else "",
                      f", rotated {p.rotation_deg:g} deg" if p.rotation_deg else ""])
    line = (f"{plural(n_holes, 'hole')} in {n_rows} {p.pattern} row{'s' if n_rows != 1 else ''} "
            f"(spacing {p.spacing:g} m, burden {p.burden:g} m{extras}), {plural(p.rigs, 'rig')} ({model_txt}); "
            f"geofence {m.x_min:g} m beyond the row starts, {m.x_max:g} m beyond the row ends (open strip: rigs "
            f"start and park there), {m.y_min:g} / {m.y_max:g} m beside the first / last row"
            f"{f'; {len(p.obstacles)} obstacle(s)' if p.obstacles else ''}.")
    if uses_general_layout(p):
        from .generate_general import describe_general
        line = f"{line} {describe_general(p)}"
    if p.purpose:
        line = f"{p.purpose.rstrip('.')}. {line}"
    return f"{line} {PARAMS_MARKER}{json.dumps(p.to_json(), sort_keys=True)}"


def regenerate(instance: Instance, models: Mapping[str, RigModel] | None = None) -> Instance:
    """Rebuild a generated bench from the parameters recorded in its description."""
    return generate(params_from_description(instance.description, instance.source or instance.name), models)


def instance_doc(instance: Instance) -> dict:
    """The JSON document of a generated bench as written to ``instances/`` (models by name, not embedded)."""
    return instance.to_json(embed_models=False)


def write_bench(instance: Instance, path: str | Path, *, overwrite: bool = False) -> None:
    """Write a generated bench; refuses to replace an existing file unless ``overwrite``."""
    write_json(instance_doc(instance), path, overwrite=overwrite)


# ---------------------------------------------------------------------------------------
# The bundled benches of instances/
# ---------------------------------------------------------------------------------------

#: rows of the paper-like pattern: 27 = rows 1-2, 53 = rows 1-4, 76 = rows 1-6
_PAPER_ROWS = (14, 13, 13, 13, 12, 11)
_PAPER_MARGINS = Margins(x_min=16.0, x_max=40.0, y_min=17.0, y_max=17.0)
_ROOMY = Margins(x_min=20.0, x_max=40.0, y_min=20.0, y_max=20.0)


def bundled_params() -> dict[str, GeneratorParams]:
    """The parameters of every bench shipped in ``instances/``, by name."""
    paper = dict(holes_per_row=_PAPER_ROWS, spacing=16.0, burden=14.0, pattern="staggered", margins=_PAPER_MARGINS,
                 rigs=3, models=("pitviper-311",), depth=15.0)
    out = {
        "bench76": GeneratorParams(
            name="bench76", purpose="Paper-like bench (Mansouri et al. 2016): 76 holes, 3 rigs, tight at the row "
                                    "starts so turning between rows is the hard part", **paper),
        "bench53": GeneratorParams(
            name="bench53", subset_rows=(1, 2, 3, 4),
            purpose="Rows 1-4 of bench76 (same hole ids and coordinates), 3 rigs", **paper),
        "bench27": GeneratorParams(
            name="bench27", subset_rows=(1, 2),
            purpose="Rows 1-2 of bench76 (same hole ids and coordinates), 3 rigs", **paper),
        "bench91": GeneratorParams(
            name="bench91", holes_per_row=(12, 11, 12, 11, 12, 11, 12, 10), spacing=16.0, burden=14.0,
            margins=_PAPER_MARGINS, rigs=2,
            purpose="Start-row experiment of the paper: 8 rows, 2 rigs (R1 starts by rows 1-4, R2 by rows 5-8)"),
        "bench300": GeneratorParams(
            name="bench300", holes_per_row=(25,) * 12, spacing=16.0, burden=14.0, rigs=5, jitter=0.3, seed=300,
            rotation_deg=30.0, margins=Margins(x_min=16.0, x_max=40.0, y_min=18.0, y_max=18.0),
            obstacles=(((60.0, 168.5), (110.0, 168.5), (110.0, 171.0), (60.0, 171.0)),),
            purpose="Scale bench: 300 holes in 12 rows, 5 rigs, rotated 30 deg, 0.3 m jitter, a strip obstacle "
                    "along the far side"),
        "tiny1": GeneratorParams(
            name="tiny1", holes_per_row=(1,), rigs=1, margins=_ROOMY,
            purpose="Unit tests: one hole, one rig, open ground"),
        "tiny2_row": GeneratorParams(
            name="tiny2_row", holes_per_row=(2,), rigs=1, margins=_ROOMY,
            purpose="Unit tests: two holes in a row, one rig (the hole-to-hole move along a row)"),
        "tiny4": GeneratorParams(
            name="tiny4", holes_per_row=(2, 2), pattern="square", rigs=2, margins=_ROOMY,
            purpose="Unit tests: 2 x 2 square pattern, two rigs (allocation and coordination)"),
        "tiny8": GeneratorParams(
            name="tiny8", holes_per_row=(4, 4), rigs=2, margins=_ROOMY,
            purpose="Unit tests: two staggered rows of 4, two rigs (turning between rows)"),
        "tiny_rules": GeneratorParams(
            name="tiny_rules", holes_per_row=(2, 2), pattern="square", rigs=2, margins=_ROOMY,
            rules={"drill_last": ["T004"], "forbid": {"R2": ["T001"]}, "headings": {"T002": [0, 180]}},
            purpose="Unit tests of the rules: T004 drilled last, R2 must not drill T001, T002 only at 0 or 180 deg"),
        "tiny_infeasible": GeneratorParams(
            name="tiny_infeasible", holes_per_row=(2,), rigs=1,
            margins=Margins(x_min=0.5, x_max=40.0, y_min=20.0, y_max=20.0),
            purpose="Infeasible on purpose: T001 is 0.5 m from the fence, so no heading puts the rig's footprint "
                    "inside; dp3 check must exit 3 naming T001"),
    }
    return out
