"""Rules of the paths (RULES.md 7-15), vectorised over the samples of each move.

Each move's samples are checked with numpy in one pass per rule: end poses
and allowed headings, spacing, gear values, curvature, sideways motion,
speed, the stop at every gear change, and reversing out of a hole.
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry import wrap_angle
from ..instance import Instance, Pose, angle_diff_deg
from ..plan import PARK, START, G, H, Move, T, X, Y
from .structure import TIME_TOL, Analysis, RigRoute, leg_label
from .violation import Collector

POS_TOL, HEAD_TOL_DEG = 0.01, 0.5  #: rule 7/8 (m, deg)
MAX_SPACING = 0.5 + 1e-6  #: rule 9 (m)
CURV_FACTOR, CURV_ABS, STILL_TURN = 1.01, 1e-6, 1e-4  #: rule 11 (-, rad, rad)
CHORD_MIN, CURV_CHORD_MIN, SIDEWAYS_DEG = 1e-3, 1e-6, 1.0  #: rules 11/12 (m, m, deg)
SPEED_FACTOR, SPEED_ABS = 1 + 1e-3, 1e-6  #: rule 13 (-, m/s)
ROUND_M = 3e-6  #: rule 13: chord slack (m) for the plan file's 6-decimal rounding of t, x and y
STILL_M = 1e-6  #: m, a chord this short is standing still (rules 13-15)


def check_paths(instance: Instance, analysis: Analysis, executed: bool, col: Collector) -> None:
    """Check every move of every known rig."""
    for route in analysis.routes:
        on_hole: dict[str, float] = {}  # target -> arrival heading (rad)
        for i, move in route.moves:
            _check_move(instance, route, i, move, on_hole, executed, col)


def _pose_gap(row: np.ndarray, pose: Pose) -> tuple[float, float]:
    return (math.hypot(row[X] - pose.x, row[Y] - pose.y),
            angle_diff_deg(math.degrees(row[H]), pose.heading_deg))


def _check_move(instance: Instance, route: RigRoute, i: int, move: Move, on_hole: dict[str, float],
                executed: bool, col: Collector) -> None:
    rid, model, p = route.rig.id, route.model, move.path
    label = leg_label(move)
    targets = {t.id for t in instance.targets}
    # --- rule 7: continuity at the first sample
    origin: Pose | None = None
    if move.origin == START:
        origin = route.rig.start
    elif move.origin in targets:
        tg = instance.target(move.origin)
        origin = Pose(tg.x, tg.y, on_hole.get(move.origin, float(p[0, H])))
    if origin is not None:
        d, dh = _pose_gap(p[0], origin)
        if d > POS_TOL or dh > HEAD_TOL_DEG:
            col.add("continuity", rid, i, p[0, T],
                    f"{label}: first sample is {d:.3f} m / {dh:.2f} deg from the pose the rig is in "
                    f"({origin.x:.3f}, {origin.y:.3f}, {origin.heading_deg:.2f} deg); limit {POS_TOL} m, "
                    f"{HEAD_TOL_DEG} deg")
    # --- rules 7 and 8: the last sample
    last = p[-1]
    if route.cut_move != i:
        if move.dest == PARK:
            d, dh = _pose_gap(last, route.rig.park)
            if d > POS_TOL or dh > HEAD_TOL_DEG:
                col.add("continuity", rid, i, last[T], f"{label}: last sample is {d:.3f} m / {dh:.2f} deg from "
                                                       f"the park pose; limit {POS_TOL} m, {HEAD_TOL_DEG} deg")
        elif move.dest in targets:
            tg = instance.target(move.dest)
            d = math.hypot(last[X] - tg.x, last[Y] - tg.y)
            if d > POS_TOL:
                col.add("continuity", rid, i, last[T],
                        f"{label}: last sample is {d:.3f} m from target {tg.id} (limit {POS_TOL} m)")
            h_deg = math.degrees(last[H])
            allowed = instance.allowed_headings_deg(tg.id)
            if not allowed or min(angle_diff_deg(h_deg, a) for a in allowed) > HEAD_TOL_DEG:
                grid = instance.settings.heading_grid_deg()
                on_grid = min(angle_diff_deg(h_deg, a) for a in grid) <= HEAD_TOL_DEG
                why = "not allowed by rules.headings" if on_grid else "off the heading grid"
                col.add("heading", rid, i, last[T],
                        f"{label}: arrival heading {h_deg % 360:.2f} deg at {tg.id} is {why} "
                        f"(allowed: {', '.join(f'{a:g}' for a in allowed)}; tolerance {HEAD_TOL_DEG} deg)")
            on_hole[tg.id] = float(last[H])
    if len(p) < 2:
        return
    t, x, y, h, g = p[:, T], p[:, X], p[:, Y], p[:, H], p[:, G]
    dt = np.diff(t)
    dx, dy = np.diff(x), np.diff(y)
    ds = np.hypot(dx, dy)
    dh = wrap_angle(np.diff(h))
    gs = g[:-1]  # gear of each stretch

    def report(rule: str, mask: np.ndarray, text) -> None:
        idx = np.flatnonzero(mask)
        if idx.size:
            k = int(idx[0])
            col.add(rule, rid, i, t[k], f"{label}: sample {k}: {text(k)}", count=int(idx.size))

    # rule 4 inside the path
    report("time", dt < -TIME_TOL, lambda k: f"time goes back from {t[k]:.6f} s to {t[k + 1]:.6f} s")
    # rule 10
    bad_gear = (g != 1.0) & (g != -1.0)
    report("gear", bad_gear, lambda k: f"gear {g[k]:g}, expected 1 or -1")
    # rule 9
    report("spacing", ds > MAX_SPACING, lambda k: f"next sample {ds[k]:.3f} m away (limit 0.5 m)")
    # rule 11
    kmax = 1.0 / model.min_turn_radius
    moving_c = ds > CURV_CHORD_MIN
    limit = np.where(moving_c, ds * kmax * CURV_FACTOR + CURV_ABS, STILL_TURN)
    report("curvature", np.abs(dh) > limit,
           lambda k: (f"heading turns {math.degrees(abs(dh[k])):.3f} deg over {ds[k]:.4f} m "
                      f"(curvature {abs(dh[k]) / ds[k]:.4f} 1/m > 1/{model.min_turn_radius:g} m)")
           if moving_c[k] else f"heading turns {math.degrees(abs(dh[k])):.4f} deg while standing still "
                               f"(limit {math.degrees(STILL_TURN):.4f} deg)")
    # rule 12
    chord = ds > CHORD_MIN
    mean_h = h[:-1] + dh / 2.0
    want = np.where(gs < 0, mean_h + math.pi, mean_h)
    off = np.abs(wrap_angle(np.arctan2(dy, dx) - want))
    report("sideways", chord & (np.degrees(off) > SIDEWAYS_DEG),
           lambda k: f"chord direction {math.degrees(off[k]):.2f} deg off the "
                     f"{'reverse' if gs[k] < 0 else 'forward'} heading (limit {SIDEWAYS_DEG} deg)")
    # rule 13
    vmax = np.where(gs < 0, model.reverse_speed, model.max_speed)
    too_fast = ds > (vmax * SPEED_FACTOR + SPEED_ABS) * np.maximum(dt, 0.0) + ROUND_M
    report("speed", too_fast & (ds > STILL_M),
           lambda k: (f"{ds[k] / dt[k]:.4f} m/s" if dt[k] > 0 else f"{ds[k]:.4f} m in no time")
           + f" in {'reverse' if gs[k] < 0 else 'forward'} (limit {vmax[k]:g} m/s)")
    # rule 14: a stop of gear_change_s between moving stretches of different gear
    moving = np.flatnonzero(ds > STILL_M)
    if moving.size > 1:
        a, b = moving[:-1], moving[1:]
        change = gs[a] != gs[b]
        if not executed and change.any():
            stop = t[b] - t[a + 1]
            short = change & (stop < model.gear_change_s - TIME_TOL)
            idx = np.flatnonzero(short)
            if idx.size:
                k = int(idx[0])
                col.add("gear-change", rid, i, t[a[k] + 1],
                        f"{label}: sample {a[k] + 1}: gear changes after a stop of {stop[k]:.3f} s "
                        f"(limit {model.gear_change_s:g} s)", count=int(idx.size))
    # rule 15
    if move.origin != START and moving.size and gs[moving[0]] != -1.0:
        k = int(moving[0])
        col.add("reverse-out", rid, i, t[k], f"{label}: leaves the hole in forward gear at sample {k} "
                                             f"(expected reverse, gear -1)")
