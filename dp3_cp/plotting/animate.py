"""An animation of a plan or an executed run: rigs moving along their paths, the
paths driven so far, piles appearing when their holes are drilled.

:func:`animate_run` returns a ``matplotlib.animation.FuncAnimation``; with
``path`` it also writes a GIF through matplotlib's ``PillowWriter``. Poses
between samples are interpolated linearly (heading unwrapped), as the
verifier does.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon as MplPolygon

from ..geometry import footprint_corners
from ..instance import Instance
from ..plan import H, T, X, Y, Move, Plan
from .bench import plot_instance, rig_colours


def _track(instance: Instance, plan: Plan, rig_id: str) -> np.ndarray:
    """(N, 4) samples t, x, y, heading (unwrapped) of a rig over the whole plan, start pose at t = 0."""
    rig = instance.rig(rig_id)
    rows = [np.array([[0.0, rig.start.x, rig.start.y, rig.start.heading]])]
    for leg in plan.rig(rig_id).legs:
        if isinstance(leg, Move):
            rows.append(leg.path[:, [T, X, Y, H]])
    tr = np.concatenate(rows)
    tr[:, 3] = np.unwrap(tr[:, 3])
    return tr


def _pose_at(track: np.ndarray, t: float) -> tuple[float, float, float]:
    ts = track[:, 0]
    return (float(np.interp(t, ts, track[:, 1])), float(np.interp(t, ts, track[:, 2])),
            float(np.interp(t, ts, track[:, 3])))


def animate_run(instance: Instance, plan: Plan, path: str | Path | None = None, ax: Axes | None = None, *,
                step_s: float = 30.0, fps: int = 10, max_frames: int = 400) -> FuncAnimation:
    """Animate ``plan`` (planned or executed) every ``step_s`` s of plan time; write a GIF to ``path``."""
    ax = plot_instance(instance, ax, rigs=False, legend=False, title=f"{plan.instance}")
    fig = ax.figure
    colours = rig_colours(instance)
    end = max(plan.ttc_s, max((r.t_end for r in plan.rigs), default=0.0))
    n = int(np.ceil(end / step_s)) + 1
    if n > max_frames:
        step_s = end / (max_frames - 1)
        n = max_frames
    tracks = {r.id: _track(instance, plan, r.id) for r in plan.rigs}
    removed = {r.id: r.removed_at_s for r in plan.rigs}
    drills = []
    for r in plan.rigs:
        acts = [leg for leg in r.legs if not isinstance(leg, Move)]
        for k, a in enumerate(acts):
            cut = r.removed_at_s is not None and a.kind == "drill" and (
                k + 1 >= len(acts) or acts[k + 1].kind != "delevel")
            if a.kind == "drill" and not cut:
                drills.append((instance.target(a.target), a.t_end, instance.model_of(r.id).pile_radius))
    pile_patches = []
    for tg, _, radius in drills:
        c = Circle((tg.x, tg.y), radius, facecolor="#b5651d", edgecolor="black", lw=0.3, visible=False, zorder=3,
                   gid="pile")
        ax.add_patch(c)
        pile_patches.append(c)
    rig_patches, trails = {}, {}
    for r in plan.rigs:
        rig_patches[r.id] = MplPolygon(np.zeros((4, 2)), closed=True, facecolor=colours[r.id], edgecolor="black",
                                       alpha=0.6, zorder=5, gid=f"rig:{r.id}")
        ax.add_patch(rig_patches[r.id])
        (trails[r.id],) = ax.plot([], [], "-", color=colours[r.id], lw=1.0, zorder=4, gid=f"trail:{r.id}")
    clock = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", fontsize=9)

    def draw(frame: int):
        t = min(frame * step_s, end)
        for rid, tr in tracks.items():
            gone = removed[rid] is not None and t >= removed[rid]
            x, y, h = _pose_at(tr, t)
            corners = footprint_corners(np.array([x]), np.array([y]), np.array([h]), instance.model_of(rid))[0]
            rig_patches[rid].set_xy(corners)
            rig_patches[rid].set_visible(not gone)
            seen = tr[tr[:, 0] <= t]
            trails[rid].set_data(np.append(seen[:, 1], x), np.append(seen[:, 2], y))
        for patch, (_, t_end, _) in zip(pile_patches, drills):
            patch.set_visible(t >= t_end)
        clock.set_text(f"t = {t / 60:.1f} min")
        return [*rig_patches.values(), *trails.values(), *pile_patches, clock]

    anim = FuncAnimation(fig, draw, frames=n, interval=1000 / fps, blit=False)
    if path is not None:
        anim.save(str(path), writer=PillowWriter(fps=fps))
    return anim
