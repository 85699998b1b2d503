"""The general bench layout of ``dp3 generate``: random patterns, curved rows, notched fences, rigs on any side.

Used by :func:`dp3_cp.generate.generate` whenever a parameter of
:data:`dp3_cp.generate_params.GENERAL_KEYS` is set or the pattern is ``random``. Steps, in
the pattern frame (rows along +x, row k at ``y = k * burden``):

1. holes: the row lattice of :func:`dp3_cp.generate.lattice_holes`, or for the
   ``random`` pattern a Poisson-disc sample (``scipy.stats.qmc.PoissonDisk``, at
   least ``min_spacing`` m apart) of as many holes as the lattice would have, over a
   rectangle of the lattice's aspect (:func:`random_extent`);
2. the fence: the rectangle at the margins around the holes, minus the
   ``fence_notches`` (an L shape is a rectangle with a corner cut out); holes
   inside an obstacle or a notch, or within ``hole_clearance`` m of one, are dropped;
3. the bend (``arc_radius`` R != 0): a point ``(x, y)`` goes to the angle
   ``(x - cx) / R`` on the circle of radius ``R + y`` about ``(cx, -R)``, ``cx``
   the middle of the lattice's rows, so row 1 keeps its spacing and the rows stay
   ``burden`` apart (R > 0 bends the row ends towards -y, R < 0 towards +y); the
   fence and the obstacles are bent with it (edges cut into 2 m pieces first);
4. rigs: start and park poses near their side or corner (:data:`dp3_cp.generate.SIDES`),
   placed by :mod:`dp3_cp.generate_poses`; starts face the pattern, parks face away;
5. rules: the explicit ``rules`` plus the seeded ``auto_rules`` and, for an
   infeasible bench, its defect (:mod:`dp3_cp.generate_rules`);
6. rotation by ``rotation_deg`` and rounding to ``decimals`` (:func:`dp3_cp.generate.bench_doc`).
"""
from __future__ import annotations

import json
import math
from typing import Any, Callable, Mapping

import numpy as np
import shapely
from scipy.stats import qmc
from shapely.geometry import Polygon

from .generate import bench_doc, lattice_holes, obstacle_polygons
from .generate_params import _ROUND, AUTO_RULES, INFEASIBLE_KINDS, SIDES, GeneratorParams, _fail, read_rings
from .generate_poses import PoseRequest, place_poses
from .generate_rules import apply_defect, auto_rules, merge_rules
from .instance import Instance, Pose, RigModel, parse_instance
from .validate import Reader

RANDOM_AREA_PER_HOLE = 2.0  #: the random pattern's rectangle has this many min_spacing**2 per hole (at least)
REACH_M = 45.0  #: a pose lies this far from its anchor at most, plus half its share of the side (m)
SEGMENT_M = 2.0  #: fence and obstacle edges are cut into pieces this long before the bend

#: per side: where along the pattern-frame fence rectangle (x0, y0, x1, y1) its poses sit, as a pair of
#: fractions (0 = x0/y0, 1 = x1/y1; None: spread along that axis), and the heading (deg) facing the pattern
_SIDE_GEOMETRY: dict[str, tuple[float | None, float | None, float]] = {
    "ends": (1.0, None, 180.0), "starts": (0.0, None, 0.0), "first": (None, 0.0, 90.0), "last": (None, 1.0, 270.0),
    "ends-first": (1.0, 0.0, 135.0), "ends-last": (1.0, 1.0, 225.0),
    "starts-first": (0.0, 0.0, 45.0), "starts-last": (0.0, 1.0, 315.0),
}


def random_holes(p: GeneratorParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A Poisson-disc pattern: positions (m), pseudo-rows (by ``burden`` bands) and ids, ordered by row then x."""
    n = sum(p.holes_per_row)
    r = p.min_spacing or min(p.spacing, p.burden)
    w, h = random_extent(p)
    side = max(w, h, 2 * r)
    rng = np.random.default_rng(p.seed)
    pts = qmc.PoissonDisk(d=2, radius=r / side, seed=rng).fill_space() * side
    pts = pts[(pts[:, 0] <= w) & (pts[:, 1] <= h)]
    if len(pts) < n:
        raise _fail("min_spacing", f"only {len(pts)} holes {r:g} m apart fit in the random pattern's "
                                   f"{w:.0f} x {h:.0f} m rectangle, {n} wanted (lower min_spacing or the count)")
    pts = pts[np.sort(rng.choice(len(pts), n, replace=False))]
    rows = np.floor(pts[:, 1] / p.burden + 0.5).astype(int)
    order = np.lexsort((pts[:, 0], rows))
    pts, rows = pts[order], rows[order]
    width = max(3, len(str(n)))
    ids = np.array([f"T{k + 1:0{width}d}" for k in range(n)])
    return pts[:, 0].copy(), pts[:, 1].copy(), rows, ids


def random_extent(p: GeneratorParams) -> tuple[float, float]:
    """Width and height (m) of the random pattern's rectangle: the lattice's aspect, an area of
    :data:`RANDOM_AREA_PER_HOLE` ``min_spacing**2`` per hole (Poisson-disc sampling fills about 1.5)."""
    r = p.min_spacing or min(p.spacing, p.burden)
    w0 = p.spacing * max(max(p.holes_per_row) - 1, 1)
    h0 = p.burden * max(p.rows - 1, 1)
    scale = math.sqrt(max(1.0, RANDOM_AREA_PER_HOLE * r * r * sum(p.holes_per_row) / (w0 * h0)))
    return w0 * scale, h0 * scale


class Bend:
    """The map of step 3 of the module docstring (identity when ``radius`` is 0)."""

    def __init__(self, radius: float, cx: float) -> None:
        self.radius, self.cx = radius, cx

    def angle(self, x: np.ndarray) -> np.ndarray:
        """The rotation (rad) the bend gives a direction at pattern-frame ``x``."""
        return np.zeros_like(x) if self.radius == 0 else -(x - self.cx) / self.radius

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        if self.radius == 0:
            return xy
        R = self.radius
        t = (xy[:, 0] - self.cx) / R
        rr = R + xy[:, 1]
        return np.column_stack([self.cx + rr * np.sin(t), -R + rr * np.cos(t)])

    def geometry(self, g: Polygon) -> Polygon:
        return g if self.radius == 0 else shapely.transform(shapely.segmentize(g, SEGMENT_M), self)


def _fence(p: GeneratorParams, box: tuple[float, float, float, float]) -> tuple[Polygon, list[Polygon]]:
    """The pattern-frame fence: the rectangle ``box`` minus the notches (which are returned too)."""
    notches = obstacle_polygons(p.fence_notches, "fence_notches")
    fence = shapely.box(*box)
    if notches:
        fence = fence.difference(shapely.union_all(notches))
        if not isinstance(fence, Polygon) or fence.is_empty or len(fence.interiors):
            raise _fail("fence_notches", "the fence minus its notches must be one polygon without holes "
                                         "(cut notches from the fence's edges, not from its inside)")
        fence = shapely.set_precision(fence, 1e-6)
    return fence, notches


def _check_bend(p: GeneratorParams, box: tuple[float, float, float, float], cx: float) -> None:
    R = p.arc_radius
    if R == 0:
        return
    near = min(R + box[1], R + box[3]) if R > 0 else min(-R - box[1], -R - box[3])
    if near < 20.0:
        raise _fail("arc_radius", f"the fence reaches within {near:.1f} m of the bend's centre; expected |arc_radius|"
                                  f" at least 20 m more than the fence's distance from row 1")
    sweep = max(abs(box[0] - cx), abs(box[2] - cx)) / abs(R)
    if sweep > 0.75 * math.pi:
        raise _fail("arc_radius", f"the rows would sweep {math.degrees(2 * sweep):.0f} deg of arc; expected at most "
                                  f"270 deg (a larger |arc_radius|)")


def pose_requests(p: GeneratorParams, models: list[RigModel], box: tuple[float, float, float, float],
                  bend: Bend) -> list[PoseRequest]:
    """Anchors and headings (bent frame) of every start and park pose, in placement order (rig by rig)."""
    starts = p.start_sides or ("ends",)
    parks = p.park_sides or starts
    wanted = [(k, "start", starts[k % len(starts)]) for k in range(p.rigs)]
    wanted += [(k, "park", parks[k % len(parks)]) for k in range(p.rigs)]
    wanted.sort(key=lambda w: (w[0], w[1] != "start"))
    per_side: dict[str, list[int]] = {}
    for j, (_, _, side) in enumerate(wanted):
        per_side.setdefault(side, []).append(j)
    x0, y0, x1, y1 = box
    out: list[PoseRequest | None] = [None] * len(wanted)
    for side, js in per_side.items():
        fx, fy, head = _SIDE_GEOMETRY[side]
        for i, j in enumerate(js):
            spread = (i + 0.5) / len(js)
            ax = x0 + (x1 - x0) * (spread if fx is None else fx)
            ay = y0 + (y1 - y0) * (spread if fy is None else fy)
            k, which, _ = wanted[j]
            h = head if which == "start" else head + 180.0
            h += math.degrees(float(bend.angle(np.array([ax]))[0]))
            a = bend(np.array([[ax, ay]]))[0]
            length = (y1 - y0) if fy is None else (x1 - x0) if fx is None else 0.0
            reach = REACH_M + length / (2 * len(js))
            out[j] = PoseRequest(k, which, side, float(a[0]), float(a[1]), h, models[k], reach)
    return [r for r in out if r is not None]


def generate_general(p: GeneratorParams, model_map: Mapping[str, RigModel]) -> Instance:
    """The bench of ``p`` laid out as the module docstring says (``model_map``: the rig models by name)."""
    names = tuple(p.models) or ("pitviper-311",)
    models = [model_map[names[k % len(names)]] for k in range(p.rigs)]
    if p.pattern == "random":
        hx, hy, hrow, ids = random_holes(p)
        cx = random_extent(p)[0] / 2.0
    else:
        hx, hy, hrow, ids = lattice_holes(p)
        cx = p.spacing * (max(p.holes_per_row) - 1) / 2.0
    m = p.margins
    box = (float(hx.min()) - m.x_min, float(hy.min()) - m.y_min, float(hx.max()) + m.x_max,
           float(hy.max()) + m.y_max)
    fence, notches = _fence(p, box)
    obstacles = obstacle_polygons(p.obstacles, "obstacles")
    cuts = obstacles + notches
    pts = shapely.points(hx, hy)
    keep = shapely.contains(fence, pts)
    if cuts:
        keep &= shapely.distance(shapely.union_all(cuts), pts) >= max(p.hole_clearance, 1e-9)
    if not keep.any():
        raise _fail("hole_clearance", "no hole is left after the obstacles, the notches and their clearance")
    hx, hy, hrow, ids = hx[keep], hy[keep], hrow[keep], ids[keep]

    _check_bend(p, box, cx)
    bend = Bend(p.arc_radius, cx)
    holes = bend(np.column_stack([hx, hy]))
    fence_b = bend.geometry(fence)
    obst_b = [bend.geometry(o) for o in obstacles]
    reqs = pose_requests(p, models, box, bend)
    placed = place_poses(fence_b, obst_b, holes, reqs, gap=p.rig_gap, clearance=p.rig_clearance)
    poses: list[tuple[Pose, Pose]] = [(placed[(k, "start")], placed[(k, "park")]) for k in range(p.rigs)]
    fence_pts = np.asarray(fence_b.exterior.coords)[:-1]
    obst_pts = [np.asarray(o.exterior.coords)[:-1] for o in obst_b]
    rig_ids = [f"R{k + 1}" for k in range(p.rigs)]
    ids, holes, obst_pts, defect_rules = apply_defect(p, ids, holes, obst_pts, poses, rig_ids, models[0])

    def build(rules: Mapping) -> Instance:
        doc = bench_doc(p, model_map, ids, holes[:, 0], holes[:, 1], fence_pts, obst_pts, poses,
                        len(np.unique(hrow)), rules=rules)
        return parse_instance(doc, f"{p.name or 'generated'} (generated)")

    explicit = merge_rules(p.rules, defect_rules)
    inst = build(explicit)
    if p.auto_rules:
        inst = build(merge_rules(explicit, auto_rules(p, inst)))
    return inst


def general_from_json(r: Reader, o: dict, num: Callable[..., float]) -> dict[str, Any]:
    """The general-layout keys of a parameter object (see :data:`GENERAL_KEYS`)."""
    notches = read_rings(r, o, "fence_notches")
    sides: dict[str, tuple[str, ...]] = {}
    for key in ("start_sides", "park_sides"):
        vals = [r.string(v, f"{key}[{k}]") for k, v in
                enumerate(r.list(r.get(o, key, "", required=False), key) or [])]
        for k, v in enumerate(vals):
            if v is not None and v not in SIDES:
                r.problem(f"{key}[{k}]", f"expected one of {', '.join(SIDES)}, got {json.dumps(v)}")
        sides[key] = tuple(v for v in vals if v)
    auto_raw = r.object(r.get(o, "auto_rules", "", required=False), "auto_rules") or {}
    auto = {}
    for k, v in auto_raw.items():
        if k not in AUTO_RULES:
            r.problem(f"auto_rules.{k}", f"unknown rule kind (expected one of {', '.join(AUTO_RULES)})")
        n = r.integer(v, f"auto_rules.{k}", minimum=0)
        if n is not None:
            auto[k] = n
    infeasible = r.string(r.get(o, "infeasible", "", required=False), "infeasible", "") or ""
    if infeasible and infeasible not in INFEASIBLE_KINDS:
        r.problem("infeasible", f"expected one of {', '.join(INFEASIBLE_KINDS)}, got {json.dumps(infeasible)}")
    decimals = r.integer(r.get(o, "decimals", "", required=False), "decimals", _ROUND, minimum=0)
    return dict(min_spacing=num("min_spacing", minimum=0.0), arc_radius=num("arc_radius"),
                hole_clearance=num("hole_clearance", minimum=0.0), fence_notches=tuple(notches),
                auto_rules=auto, infeasible=infeasible, decimals=_ROUND if decimals is None else decimals, **sides)


def describe_general(p: GeneratorParams) -> str:
    """The readable sentence about the general layout's features, for the description."""
    bits = []
    if p.pattern == "random":
        bits.append(f"random (Poisson-disc) positions at least {p.min_spacing or min(p.spacing, p.burden):g} m apart")
    if p.arc_radius:
        bits.append(f"rows bent along arcs (row 1 radius {p.arc_radius:g} m)")
    if p.fence_notches:
        bits.append(f"{len(p.fence_notches)} notch(es) cut from the fence")
    if p.hole_clearance:
        bits.append(f"holes within {p.hole_clearance:g} m of an obstacle or notch dropped")
    starts = p.start_sides or ("ends",)
    bits.append(f"rigs start at {'/'.join(starts)} and park at {'/'.join(p.park_sides or starts)}")
    if p.auto_rules:
        bits.append("seeded rules " + ", ".join(f"{k} {v}" for k, v in sorted(p.auto_rules.items())))
    if p.infeasible:
        bits.append(f"INFEASIBLE on purpose ({p.infeasible})")
    return "General layout: " + "; ".join(bits) + "."
