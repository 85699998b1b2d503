"""Maps of a bench and of a plan (matplotlib).

:func:`plot_instance` draws the geofence, obstacles, holes with their ids and
the rigs' start and park footprints; :func:`plot_plan` adds, per rig, the
paths of its moves (forward solid, reverse dashed, gear changes as small
rings), the rig's heading at each hole as a small rig shape whose nose (the
drill end) sits on the hole and points where the rig faces (so a rig that
reverses along a row shows noses pointing back along its path), the
number of each hole in the rig's drilling order, and the piles as discs of
the drilling rig's ``pile_radius`` (to scale). Every function takes ``ax=None`` (a new figure) and returns
the Axes. Footprints come from :func:`dp3_cp.geometry.footprint_corners`.
Artists carry a ``gid`` (``"hole"``, ``"geofence"``, ``"path:R1"``, ...) so
tests and callers can find them.
"""
from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import to_rgba
from matplotlib.collections import PatchCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon as MplPolygon

from ..geometry import footprint_corners
from ..instance import Instance, Pose
from ..plan import G, H, Plan, X, Y

FENCE_COLOUR = "#2e8b57"
OBSTACLE_COLOUR = "#8b5a2b"
HOLE_COLOUR = "#404040"


def rig_colours(instance: Instance) -> dict[str, tuple]:
    """One colour per rig, in rig order (matplotlib's tab10 cycle)."""
    cmap = plt.get_cmap("tab10")
    return {r.id: cmap(k % 10) for k, r in enumerate(instance.rigs)}


def _new_ax(ax: Axes | None, instance: Instance) -> Axes:
    if ax is not None:
        return ax
    xs, ys = zip(*instance.geofence)
    w, h = max(xs) - min(xs), max(ys) - min(ys)
    scale = 11.0 / max(w, h, 1e-9)
    _, ax = plt.subplots(figsize=(max(5.0, w * scale + 1.5), max(4.0, h * scale + 1.2)))
    return ax


def _footprint_patch(pose: Pose, instance: Instance, rig_id: str, **kw) -> MplPolygon:
    c = footprint_corners(np.array([pose.x]), np.array([pose.y]), np.array([pose.heading]),
                          instance.model_of(rig_id))[0]
    return MplPolygon(c, closed=True, **kw)


def plot_instance(instance: Instance, ax: Axes | None = None, *, hole_ids: bool | None = None,
                  rigs: bool = True, title: str | None = None, legend: bool = True) -> Axes:
    """The bench: geofence, obstacles, holes (with ids), rigs at start (solid) and park (hatched).

    ``hole_ids`` defaults to True up to 120 holes (labels crowd bigger benches).
    """
    ax = _new_ax(ax, instance)
    fence = MplPolygon(np.array(instance.geofence), closed=True, fill=False, edgecolor=FENCE_COLOUR, lw=2.0,
                       label="geofence", gid="geofence", zorder=1)
    ax.add_patch(fence)
    for k, ob in enumerate(instance.obstacles):
        ax.add_patch(MplPolygon(np.array(ob), closed=True, facecolor=OBSTACLE_COLOUR, edgecolor="black", alpha=0.6,
                                label="obstacle" if k == 0 else None, gid="obstacle", zorder=1))
    tx = np.array([t.x for t in instance.targets])
    ty = np.array([t.y for t in instance.targets])
    ax.plot(tx, ty, "o", ms=4, color=HOLE_COLOUR, label="hole", gid="hole", zorder=4)
    if hole_ids is None:
        hole_ids = len(instance.targets) <= 120
    if hole_ids:
        for t in instance.targets:
            ax.annotate(t.id, (t.x, t.y), xytext=(3, 3), textcoords="offset points", fontsize=6, color=HOLE_COLOUR,
                        gid="hole_id", zorder=5)
    _plot_rules(ax, instance)
    if rigs:
        colours = rig_colours(instance)
        for r in instance.rigs:
            col = colours[r.id]
            ax.add_patch(_footprint_patch(r.start, instance, r.id, facecolor=col, edgecolor="black", alpha=0.45,
                                          lw=0.8, gid=f"start:{r.id}", zorder=3))
            ax.add_patch(_footprint_patch(r.park, instance, r.id, facecolor="none", edgecolor=col, hatch="///",
                                          lw=1.2, gid=f"park:{r.id}", zorder=3))
            for pose in (r.start, r.park):
                corners = footprint_corners(np.array([pose.x]), np.array([pose.y]), np.array([pose.heading]),
                                            instance.model_of(r.id))[0]
                cx, cy = corners.mean(axis=0)
                ax.plot([pose.x], [pose.y], marker=".", color="black", ms=3, gid=f"bit:{r.id}", zorder=6)
                ax.annotate(r.id, (cx, cy), fontsize=7, ha="center", va="center", color="black",
                            gid=f"label:{r.id}", zorder=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.autoscale_view()
    if title is None:
        title = f"{instance.name}: {len(instance.targets)} holes, {len(instance.rigs)} rigs"
    ax.set_title(title)
    if legend:
        _legend(ax, instance, rigs=rigs)
    return ax


def _plot_rules(ax: Axes, instance: Instance) -> None:
    """Drill-last holes ringed in red; heading rules as short ticks of the allowed headings."""
    last = [instance.target(t) for t in instance.rules.drill_last]
    if last:
        ax.plot([t.x for t in last], [t.y for t in last], "o", ms=10, mfc="none", mec="crimson", mew=1.5,
                gid="drill_last", zorder=4)
    tick = 3.0
    for tid, heads in instance.rules.headings.items():
        t = instance.target(tid)
        for h in heads:
            a = math.radians(h)
            ax.plot([t.x, t.x + tick * math.cos(a)], [t.y, t.y + tick * math.sin(a)], color="purple", lw=1.5,
                    gid="heading_rule", zorder=4)


def _legend(ax: Axes, instance: Instance, *, rigs: bool, plan: bool = False, order: bool = False) -> None:
    handles = [Line2D([], [], color=FENCE_COLOUR, lw=2, label="geofence"),
               Line2D([], [], marker="o", ls="", color=HOLE_COLOUR, ms=4, label="hole")]
    if instance.obstacles:
        handles.append(Patch(facecolor=OBSTACLE_COLOUR, alpha=0.6, label="obstacle"))
    if instance.rules.drill_last:
        handles.append(Line2D([], [], marker="o", ls="", ms=10, mfc="none", mec="crimson", label="drill last"))
    if instance.rules.headings:
        handles.append(Line2D([], [], color="purple", lw=1.5, label="allowed headings (rule)"))
    if instance.rules.forbid:
        txt = "; ".join(f"{r} not {', '.join(sorted(h))}" for r, h in instance.rules.forbid.items() if h)
        handles.append(Line2D([], [], ls="", label=f"forbid: {txt}"))
    if rigs:
        colours = rig_colours(instance)
        for r in instance.rigs:
            handles.append(Patch(facecolor=colours[r.id], alpha=0.6, label=f"{r.id} ({r.model})"))
        handles.append(Patch(facecolor="grey", alpha=0.45, edgecolor="black", label="start footprint"))
        handles.append(Patch(facecolor="none", edgecolor="grey", hatch="///", label="park footprint"))
        handles.append(Line2D([], [], marker=".", ls="", color="black", ms=5, label="drill bit (front)"))
    if plan:
        handles += [Line2D([], [], color="grey", lw=1.5, label="forward"),
                    Line2D([], [], color="grey", lw=1.5, ls="--", label="reverse"),
                    Line2D([], [], ls="", marker="o", ms=3.5, mfc="white", mec="grey", label="change of gear"),
                    Line2D([], [], ls="", marker=_RIG_MARKER, ms=9, color="grey",
                           label="rig at the hole (nose: drill end)"),
                    Line2D([], [], ls="", marker="o", ms=7, mfc=(0.5, 0.5, 0.5, 0.45), mec="grey",
                           label="pile (to scale)")]
        if order:
            handles.append(Line2D([], [], ls="", marker="$1$", ms=6, color="grey", label="drilling order of the rig"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def _gear_runs(path: np.ndarray) -> list[tuple[int, int, int]]:
    """Runs (first, last sample, gear) of constant gear along a path; a stretch i->i+1 has gear path[i]."""
    if len(path) < 2:
        return []
    gears = path[:-1, G]
    cut = np.flatnonzero(np.diff(gears) != 0) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [len(path) - 1]])
    return [(int(s), int(e), int(gears[s])) for s, e in zip(starts, ends)]


#: legend marker of the rig shape drawn at each hole: a house-shaped pentagon, nose to the right
_RIG_MARKER = [(-1.0, -0.45), (0.45, -0.45), (1.0, 0.0), (0.45, 0.45), (-1.0, 0.45), (-1.0, -0.45)]


def _rig_glyph(x: float, y: float, heading: float, length: float, width: float) -> np.ndarray:
    """Corners of the rig shape at a hole: nose on (x, y) (m), body ``length`` m behind it along ``heading`` (rad)."""
    c, s = math.cos(heading), math.sin(heading)
    local = np.array([(-length, -width / 2), (-0.3 * length, -width / 2), (0.0, 0.0),
                      (-0.3 * length, width / 2), (-length, width / 2)])
    return np.column_stack([x + local[:, 0] * c - local[:, 1] * s, y + local[:, 0] * s + local[:, 1] * c])


def plot_plan(instance: Instance, plan: Plan, ax: Axes | None = None, *, hole_ids: bool | None = None,
              arrow_length: float | None = None, footprints: bool = False, title: str | None = None,
              legend: bool = True, order: bool | None = None) -> Axes:
    """A plan over its bench: paths coloured by rig (reverse dashed), the rig's heading at each hole,
    drilling order, piles.

    ``arrow_length`` (m, default 0.4 rig lengths) is the length of the rig shape drawn at each hole
    (nose on the hole, pointing where the rig faces); ``footprints`` outlines the whole rig at every
    hole it drills (to see how it fits near the fence); ``order`` numbers each rig's holes 1, 2, ...
    in drilling order, in the rig's colour (default: up to 120 holes, as the hole ids).
    """
    ax = _new_ax(ax, instance)
    if title is None:
        title = (f"{instance.name}: {len(instance.targets)} holes, {len(instance.rigs)} rigs, "
                 f"TTC {plan.ttc_s:,.0f} s ({plan.ttc_s / 60:.1f} min)")
    if order is None:
        order = len(instance.targets) <= 120
    plot_instance(instance, ax, hole_ids=hole_ids, title=title, legend=False)
    colours = rig_colours(instance)
    if arrow_length is None:
        arrow_length = 0.4 * min((instance.models[r.model].length for r in instance.rigs), default=10.0)
    width = 0.4 * arrow_length
    piles = []
    target_ids = {t.id for t in instance.targets}
    rig_ids = {r.id for r in instance.rigs}
    for rp in plan.rigs:
        col = colours.get(rp.id, "black")
        for mv in rp.moves():
            for s, e, gear in _gear_runs(mv.path):
                seg = mv.path[s:e + 1]
                ax.plot(seg[:, X], seg[:, Y], color=col, lw=1.2, ls="--" if gear < 0 else "-",
                        gid=f"path:{rp.id}:{'reverse' if gear < 0 else 'forward'}", zorder=2)
            cusps = [s for s, _, _ in _gear_runs(mv.path)[1:]]
            if cusps:
                ax.plot(mv.path[cusps, X], mv.path[cusps, Y], ls="", marker="o", ms=3, mfc="white", mec=col,
                        mew=0.8, gid=f"cusp:{rp.id}", zorder=3)
            if mv.dest != "park":
                end = mv.path[-1]
                ax.add_patch(MplPolygon(_rig_glyph(end[X], end[Y], end[H], arrow_length, width), closed=True,
                                        facecolor=col, edgecolor="black", lw=0.4, alpha=0.85,
                                        gid=f"heading:{rp.id}", zorder=5))
                if footprints and rp.id in rig_ids:
                    ax.add_patch(_footprint_patch(Pose(end[X], end[Y], end[H]), instance, rp.id, fill=False,
                                                  edgecolor=col, lw=0.6, alpha=0.6, gid=f"footprint:{rp.id}",
                                                  zorder=2))
        radius = instance.model_of(rp.id).pile_radius if rp.id in rig_ids else 1.0
        drilled = [a.target for a in rp.activities() if a.kind == "drill" and a.target in target_ids]
        for n, tid in enumerate(drilled, start=1):
            t = instance.target(tid)
            piles.append(Circle((t.x, t.y), radius, facecolor=to_rgba(col, 0.45), edgecolor=col, lw=1.0))
            if order:
                ax.annotate(str(n), (t.x, t.y), xytext=(0, -5), textcoords="offset points", fontsize=6.5,
                            fontweight="bold", color=col, va="top", ha="center", gid=f"order:{rp.id}", zorder=6)
    if piles:
        ax.add_collection(PatchCollection(piles, match_original=True, gid="piles", zorder=4.5))  # over the hole dots
    if legend:
        _legend(ax, instance, rigs=True, plan=True, order=order)
    return ax
