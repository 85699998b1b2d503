"""Helpers of the motion tests: purpose-built benches and the path rules of docs/RULES.md."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dp3_cp.geometry import footprint_polygons, wrap_angle
from dp3_cp.instance import Instance, Pose, Rig, RigModel, Settings, Target, load_rig_model

MODELS = Path(__file__).resolve().parents[2] / "models"


@pytest.fixture(scope="session")
def pv311() -> RigModel:
    return load_rig_model(MODELS / "pitviper-311.json")


def make_bench(model: RigModel, rows: int = 2, per_row: int = 3, spacing: float = 16.0, burden: float = 14.0,
               margins: tuple[float, float, float, float] = (20.0, 40.0, 20.0, 20.0), stagger: bool = True,
               obstacles=(), name: str = "motion-test") -> Instance:
    """Staggered rows along +x; fence ``margins`` (x_min, x_max, y_min, y_max) beyond the holes."""
    ts = []
    for r in range(rows):
        for c in range(per_row):
            x = c * spacing + (spacing / 2 if stagger and r % 2 else 0.0)
            ts.append(Target(f"T{r}{c}", x, r * burden, 15.0))
    xs, ys = [t.x for t in ts], [t.y for t in ts]
    x0, x1 = min(xs) - margins[0], max(xs) + margins[1]
    y0, y1 = min(ys) - margins[2], max(ys) + margins[3]
    fence = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
    xs_open = max(xs) + 0.6 * margins[1]
    rig = Rig("R1", model.name, Pose(xs_open, min(ys) + 2.0, math.pi), Pose(xs_open + 8.0, max(ys) - 2.0, 0.0))
    return Instance(name, fence, tuple(ts), (rig,), {model.name: model}, Settings(), obstacles=tuple(obstacles))


def path_rule_problems(path: np.ndarray, model: RigModel, leaves_hole: bool) -> list[str]:
    """Breaches of RULES.md 9-15 by one sampled path (t, x, y, heading rad, gear)."""
    out = []
    t, x, y, h, g = path.T
    ds = np.hypot(np.diff(x), np.diff(y))
    dt = np.diff(t)
    dh = np.abs(wrap_angle(np.diff(h)))
    if np.any(ds > 0.5 + 1e-6):
        out.append(f"spacing {ds.max()}")
    if np.any(dt < -1e-12):
        out.append("time goes back")
    if not np.all(np.isin(g, (1.0, -1.0))):
        out.append("gear values")
    moving = ds > 1e-6
    if np.any(dh[moving] > ds[moving] / model.min_turn_radius * 1.01 + 1e-6):
        out.append("curvature")
    if np.any(dh[~moving] > 1e-4):
        out.append("turn on the spot")
    chord = np.arctan2(np.diff(y), np.diff(x))
    mean_h = h[:-1] + wrap_angle(h[1:] - h[:-1]) / 2
    dirn = np.where(g[:-1] > 0, mean_h, mean_h + math.pi)
    big = ds > 1e-3
    if np.any(np.abs(wrap_angle(chord - dirn))[big] > math.radians(1.0)):
        out.append("sideways")
    speed = np.where(g[:-1] > 0, model.max_speed, model.reverse_speed)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(dt > 0, ds / dt, np.where(ds > 0, np.inf, 0.0))
    if np.any(v > speed * (1 + 1e-3) + 1e-6):
        out.append("speed")
    # gear changes: stand still for gear_change_s
    for i in range(1, len(path)):
        if g[i] != g[i - 1]:
            a = i
            while a > 0 and ds[a - 1] <= 1e-9:
                a -= 1
            b = i
            while b < len(ds) and ds[b] <= 1e-9:
                b += 1
            if t[b] - t[a] < model.gear_change_s - 1e-6:
                out.append(f"gear change at {i} held {t[b] - t[a]}")
    if leaves_hole:
        first = int(np.argmax(ds > 0)) if np.any(ds > 0) else None
        if first is not None and g[first] != -1:
            out.append("does not leave in reverse")
    return out


def footprints_inside(path: np.ndarray, instance: Instance, model: RigModel) -> bool:
    fence = instance.geofence_polygon()
    polys = footprint_polygons(path[:, 1], path[:, 2], path[:, 3], model)
    return bool(np.all(fence.contains(polys)))


def min_pile_distance(path: np.ndarray, model: RigModel, x: float, y: float) -> float:
    """Smallest distance (m) from a point to the sampled footprints (shapely, independent of world.py)."""
    import shapely
    polys = footprint_polygons(path[:, 1], path[:, 2], path[:, 3], model)
    return float(shapely.distance(polys, shapely.Point(x, y)).min())


class Helpers:
    """The helpers above, handed to tests as a fixture (test modules cannot import conftest)."""

    make_bench = staticmethod(make_bench)
    path_rule_problems = staticmethod(path_rule_problems)
    footprints_inside = staticmethod(footprints_inside)
    min_pile_distance = staticmethod(min_pile_distance)


@pytest.fixture(scope="session")
def mh() -> Helpers:
    return Helpers()
