"""Geometric sanity of a bench before any planning (``dp3 check``).

:func:`check_instance` finds what makes a bench infeasible on its face: holes
outside the geofence or inside an obstacle, holes where no allowed heading
puts the footprint of any rig allowed to drill them inside the fence and clear
of obstacles, holes forbidden to every rig, and start or park poses whose
footprint leaves the fence, meets an obstacle or overlaps the start or park
footprint of another rig, or park footprints on a hole's pile. It is pure (no
printing, no files) so the planners reuse it to explain an infeasible bench.

The tolerances are those of the verifier (docs/RULES.md): footprints are
shrunk by 1 mm before the fence, obstacle and overlap tests, and a footprint
touches a pile when it comes closer than ``pile_radius - 1e-3`` m to the hole.
All tests run as vectorised shapely predicates over arrays of footprints from
:func:`dp3_cp.geometry.footprint_polygons`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from .geometry import footprint_polygons
from .instance import Instance

SHRINK = 1e-3  #: footprints are shrunk by this much (m) before fence, obstacle and overlap tests
PILE_TOL = 1e-3  #: a footprint touches a pile closer than pile_radius - PILE_TOL (m)

#: kinds of problem, in the order they are reported
KINDS = ("hole_outside_geofence", "hole_in_obstacle", "hole_no_heading", "hole_forbidden_to_all",
         "pose_outside_geofence", "pose_in_obstacle", "pose_overlap", "park_on_pile")


@dataclass(frozen=True)
class CheckProblem:
    """One reason a bench is infeasible: its ``kind`` (see :data:`KINDS`), the hole or rig id, a message."""

    kind: str
    id: str
    message: str

    def __str__(self) -> str:
        return f"{self.id}: {self.message} [{self.kind}]"


@dataclass(frozen=True)
class CheckSummary:
    """Figures of a bench: counts, fence area (m^2), feasible headings per hole (min, median)."""

    name: str
    holes: int
    rigs: int
    area_m2: float
    headings_min: int
    headings_median: float

    def __str__(self) -> str:
        return (f"{self.name}: {self.holes} hole{'s' if self.holes != 1 else ''}, {self.rigs} "
                f"rig{'s' if self.rigs != 1 else ''}, geofence {self.area_m2:,.0f} m2 ({self.area_m2 / 1e4:.2f} ha), "
                f"feasible headings per hole min {self.headings_min} median {self.headings_median:g}")


def feasible_headings(instance: Instance) -> dict[str, tuple[float, ...]]:
    """Per hole, the allowed grid headings (deg) at which the footprint of at least one rig
    allowed to drill it lies inside the geofence and clear of every obstacle."""
    fence = instance.geofence_polygon()
    obstacles = instance.obstacle_polygons()
    obs_union = shapely.union_all(obstacles) if obstacles else None
    shapely.prepare(fence)
    if obs_union is not None:
        shapely.prepare(obs_union)
    tids, xs, ys, hs = [], [], [], []
    for t in instance.targets:
        for h in instance.allowed_headings_deg(t.id):
            tids.append(t.id)
            xs.append(t.x)
            ys.append(t.y)
            hs.append(h)
    xs_a, ys_a, hs_a = np.array(xs, float), np.array(ys, float), np.radians(np.array(hs, float))
    ok_any = np.zeros(len(tids), dtype=bool)
    tid_a = np.array(tids, dtype=object)
    for mname in sorted({r.model for r in instance.rigs}):
        model = instance.models[mname]
        rigs = [r.id for r in instance.rigs if r.model == mname]
        may = np.array([any(instance.may_drill(r, t) for r in rigs) for t in tids], dtype=bool)
        if not may.any():
            continue
        polys = footprint_polygons(xs_a[may], ys_a[may], hs_a[may], model, inflate=-SHRINK)
        ok = shapely.contains(fence, polys)
        if obs_union is not None:
            ok &= ~shapely.intersects(obs_union, polys)
        ok_any[np.flatnonzero(may)[ok]] = True
    out: dict[str, list[float]] = {t.id: [] for t in instance.targets}
    for tid, h, ok in zip(tid_a, hs, ok_any):
        if ok:
            out[tid].append(h)
    return {k: tuple(v) for k, v in out.items()}


def check_instance(instance: Instance) -> list[CheckProblem]:
    """Every geometric reason the bench cannot be solved (empty when none is found)."""
    problems: list[CheckProblem] = []
    fence = instance.geofence_polygon()
    obstacles = instance.obstacle_polygons()
    obs_arr = np.array(obstacles, dtype=object)
    pts = shapely.points(np.array([t.x for t in instance.targets]), np.array([t.y for t in instance.targets]))

    # holes: inside the fence, outside obstacles
    inside = shapely.contains(fence, pts)
    in_obs = (shapely.intersects(obs_arr[:, None], pts[None, :]) if len(obstacles)
              else np.zeros((0, len(pts)), dtype=bool))
    for k, t in enumerate(instance.targets):
        if not inside[k]:
            problems.append(CheckProblem("hole_outside_geofence", t.id,
                                         f"hole at ({t.x:g}, {t.y:g}) lies outside the geofence"))
        for j in np.flatnonzero(in_obs[:, k]):
            problems.append(CheckProblem("hole_in_obstacle", t.id,
                                         f"hole at ({t.x:g}, {t.y:g}) lies inside obstacles[{j}]"))
    # holes: some rig may drill them, at some allowed heading that fits
    heads = feasible_headings(instance)
    for t in instance.targets:
        allowed_by = [r.id for r in instance.rigs if instance.may_drill(r.id, t.id)]
        if not allowed_by:
            problems.append(CheckProblem("hole_forbidden_to_all", t.id,
                                         "every rig is forbidden to drill this hole (rules.forbid)"))
        elif (inside[k := instance.target_index(t.id)] and not in_obs[:, k].any()
              and not heads[t.id]):
            allowed = ", ".join(f"{h:g}" for h in instance.allowed_headings_deg(t.id))
            problems.append(CheckProblem("hole_no_heading", t.id,
                                         f"no allowed heading ({allowed} deg) puts the footprint of a rig allowed "
                                         f"to drill it inside the geofence and clear of obstacles"))

    # start and park poses
    if instance.rigs:
        poses = [(r.id, which, getattr(r, which)) for r in instance.rigs for which in ("start", "park")]
        polys = np.empty(len(poses), dtype=object)
        for k, (rid, _, pose) in enumerate(poses):
            model = instance.model_of(rid)
            polys[k] = footprint_polygons(np.array([pose.x]), np.array([pose.y]), np.array([pose.heading]),
                                          model, inflate=-SHRINK)[0]
        in_fence = shapely.contains(fence, polys)
        meets = (shapely.intersects(obs_arr[:, None], polys[None, :]) if len(obstacles)
                 else np.zeros((0, len(polys)), dtype=bool))
        overlap = shapely.intersects(polys[:, None], polys[None, :])
        for k, (rid, which, pose) in enumerate(poses):
            where = f"{which} pose ({pose.x:g}, {pose.y:g}, {pose.heading_deg:g} deg)"
            if not in_fence[k]:
                problems.append(CheckProblem("pose_outside_geofence", rid, f"footprint at the {where} leaves the "
                                                                           f"geofence"))
            for j in np.flatnonzero(meets[:, k]):
                problems.append(CheckProblem("pose_in_obstacle", rid, f"footprint at the {where} meets "
                                                                      f"obstacles[{j}]"))
            for j in range(k + 1, len(poses)):
                other, owhich, _ = poses[j]
                if overlap[k, j] and other != rid:
                    problems.append(CheckProblem("pose_overlap", rid, f"footprint at the {where} overlaps the "
                                                                      f"{owhich} footprint of {other}"))
        # park footprints on piles: every hole is drilled before the rigs park
        park_idx = [k for k, (_, w, _) in enumerate(poses) if w == "park"]
        radius = np.array([_pile_radius(instance, t.id) for t in instance.targets])
        dist = shapely.distance(polys[park_idx][:, None], pts[None, :])
        for row, k in enumerate(park_idx):
            rid, _, pose = poses[k]
            for j in np.flatnonzero(dist[row] < radius - PILE_TOL):
                t = instance.targets[j]
                problems.append(CheckProblem("park_on_pile", rid, f"footprint at the park pose ({pose.x:g}, "
                                                                  f"{pose.y:g}, {pose.heading_deg:g} deg) lies on "
                                                                  f"the pile of {t.id}"))
    return problems


def _pile_radius(instance: Instance, target_id: str) -> float:
    """Smallest pile radius (m) the hole can get: over the models of the rigs allowed to drill it."""
    radii = [instance.models[r.model].pile_radius for r in instance.rigs if instance.may_drill(r.id, target_id)]
    return min(radii) if radii else 0.0


def summarize(instance: Instance) -> CheckSummary:
    """Counts, fence area and feasible-heading figures of a bench."""
    counts = [len(h) for h in feasible_headings(instance).values()]
    return CheckSummary(instance.name, len(instance.targets), len(instance.rigs), instance.geofence_polygon().area,
                        min(counts) if counts else 0, float(np.median(counts)) if counts else math.nan)
