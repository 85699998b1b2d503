"""Straight moves sampled the way plan files want them (for tests and hand-built plans).

These helpers only sample given straight motions at the rig model's speeds;
they plan nothing. A path is the (N, 5) array of :class:`~dp3_cp.plan.Move`:
t (s), x, y (m), heading (rad), gear (+1 forward, -1 reverse).
"""
from __future__ import annotations

import math

import numpy as np

from ..instance import RigModel
from ..plan import Activity


def straight_path(x: float, y: float, heading: float, distance: float, t0: float, model: RigModel, *,
                  step: float = 0.25, speed: float | None = None) -> np.ndarray:
    """Drive ``distance`` m along ``heading`` (rad) from bit position (x, y), starting at ``t0`` s.

    ``distance > 0`` drives forward at ``model.max_speed``, ``< 0`` reverses at
    ``model.reverse_speed`` (``speed`` overrides, m/s); samples at most ``step``
    m apart. Every sample carries the gear of the motion.
    """
    gear = 1.0 if distance >= 0 else -1.0
    v = speed if speed is not None else (model.max_speed if gear > 0 else model.reverse_speed)
    n = max(1, math.ceil(abs(distance) / step - 1e-9))
    s = np.linspace(0.0, distance, n + 1)
    out = np.empty((n + 1, 5))
    out[:, 0] = t0 + np.abs(s) / v
    out[:, 1] = x + s * math.cos(heading)
    out[:, 2] = y + s * math.sin(heading)
    out[:, 3] = heading
    out[:, 4] = gear
    return out


def arc_path(x: float, y: float, heading: float, distance: float, curvature: float, t0: float,
             model: RigModel, *, step: float = 0.25, speed: float | None = None) -> np.ndarray:
    """Drive ``distance`` m (sign = gear) on a circular arc of ``curvature`` (1/m, > 0 turns left
    when driving forward) from bit pose (x, y, heading), starting at ``t0`` s; samples <= ``step`` m apart.
    """
    gear = 1.0 if distance >= 0 else -1.0
    v = speed if speed is not None else (model.max_speed if gear > 0 else model.reverse_speed)
    n = max(1, math.ceil(abs(distance) / step - 1e-9))
    s = np.linspace(0.0, distance, n + 1)
    h = heading + curvature * s
    if abs(curvature) < 1e-12:
        px, py = x + s * math.cos(heading), y + s * math.sin(heading)
    else:
        px = x + (np.sin(h) - math.sin(heading)) / curvature
        py = y - (np.cos(h) - math.cos(heading)) / curvature
    return np.column_stack([t0 + np.abs(s) / v, px, py, h, np.full(n + 1, gear)])


def hold(path: np.ndarray, seconds: float) -> np.ndarray:
    """``path`` with one more sample: its last pose repeated ``seconds`` s later."""
    last = path[-1].copy()
    last[0] += seconds
    return np.vstack([path, last])


def join(*paths: np.ndarray) -> np.ndarray:
    """Concatenate paths that meet end to start; the joint keeps the later path's first sample."""
    parts = [p[:-1] for p in paths[:-1]] + [paths[-1]]
    return np.concatenate(parts)


def continue_from(path: np.ndarray, distance: float, model: RigModel, **kw) -> np.ndarray:
    """A straight drive of ``distance`` m (sign = gear) from the last sample of ``path``, joined to it."""
    x, y, h, t = path[-1, 1], path[-1, 2], path[-1, 3], path[-1, 0]
    return join(path, straight_path(x, y, h, distance, t, model, **kw))


def nominal_dwell(target_id: str, t: float, model: RigModel, drill_s: float) -> list[Activity]:
    """Level, drill (``drill_s`` s) and de-level on a hole from ``t`` (s), back to back at the
    model's nominal times."""
    lv, dr = t + model.level_s, t + model.level_s + drill_s
    return [Activity("level", target_id, t, lv), Activity("drill", target_id, lv, dr),
            Activity("delevel", target_id, dr, dr + model.delevel_s)]
