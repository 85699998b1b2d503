"""Gantt charts of plans and executed runs: per rig, tramming, levelling, drilling,
de-levelling and waiting over time; planned against executed.

What counts as waiting is read off the legs: a gap between two legs, and a
stand-still inside a move that is not a gear change (at a gear change, the
time beyond the rig model's ``gear_change_s``). Bars carry a ``gid``
(``"gantt:R1:plan:drill"``, ...) so callers and tests can find them.

An unplanned stop (``dp3 simulate --stop``) lengthens whatever the rig was doing
in the executed plan (a drilling, a stand-still in a move); given as ``stops``
it is drawn over the executed lane in its own colour.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.patches import Patch
import numpy as np

from typing import Iterable

from ..instance import Instance
from ..plan import G, T, X, Y, Activity, Move, Plan, RigPlan

KIND_COLOURS = {"move": "#4c72b0", "level": "#dd8452", "drill": "#c44e52", "delevel": "#8172b3",
                "wait": "#d0d0d0", "stop": "#f2c14e"}
KIND_LABELS = {"move": "tramming", "level": "levelling", "drill": "drilling", "delevel": "de-levelling",
               "wait": "waiting", "stop": "unplanned stop"}


def _move_segments(path: np.ndarray, gear_change_s: float) -> list[tuple[str, float, float]]:
    """(kind, t0, t1) pieces of a move: tramming, and waiting at stand-stills (s)."""
    out: list[tuple[str, float, float]] = []
    n = len(path)
    if n < 2:
        return out
    ds = np.hypot(np.diff(path[:, X]), np.diff(path[:, Y]))
    i = 0
    cur = float(path[0, T])
    while i < n - 1:
        if ds[i] > 1e-9:
            i += 1
            continue
        j = i
        while j < n - 1 and ds[j] <= 1e-9:
            j += 1
        t0, t1 = float(path[i, T]), float(path[j, T])
        change = i > 0 and j < n - 1 and path[i - 1, G] != path[j, G]
        wait0 = t0 + (min(gear_change_s, t1 - t0) if change else 0.0)
        if t1 > wait0 + 1e-9:
            if wait0 > cur:
                out.append(("move", cur, wait0))
            out.append(("wait", wait0, t1))
            cur = t1
        i = j
    end = float(path[-1, T])
    if end > cur:
        out.append(("move", cur, end))
    return out


def rig_segments(instance: Instance, rp: RigPlan) -> list[tuple[str, float, float]]:
    """(kind, t_start, t_end) of every bar of one rig (s): its legs and its waits."""
    model = instance.model_of(rp.id)
    out: list[tuple[str, float, float]] = []
    prev_end = 0.0
    for leg in rp.legs:
        if leg.t_start > prev_end + 1e-6:
            out.append(("wait", prev_end, leg.t_start))
        if isinstance(leg, Move):
            out += _move_segments(leg.path, model.gear_change_s)
        else:
            assert isinstance(leg, Activity)
            out.append((leg.kind, leg.t_start, leg.t_end))
        prev_end = max(prev_end, leg.t_end)
    return out


def applied_stops(executed: Plan, stops: Iterable) -> list[tuple[str, float, float]]:
    """(rig, t_s, seconds) of the stops (objects with ``rig``, ``t``, ``seconds``, e.g.
    :class:`dp3_cp.execute.contingency.Stop`) that took effect: those before the rig parked or left."""
    out = []
    for c in stops:
        try:
            r = executed.rig(c.rig)
        except KeyError:
            continue
        end = r.removed_at_s if r.removed_at_s is not None else (r.legs[-1].t_end if r.legs else 0.0)
        if c.t < end:
            out.append((c.rig, float(c.t), float(c.seconds)))
    return out


def plot_gantt(instance: Instance, plan: Plan, executed: Plan | None = None, ax: Axes | None = None, *,
               title: str | None = None, minutes: bool = True,
               stops: Iterable[tuple[str, float, float]] = ()) -> Axes:
    """Per rig, the planned bars (upper lane) and, if given, the executed ones (lower lane).

    ``stops``: (rig, t_s, seconds) of unplanned stops (:func:`applied_stops`), drawn over the executed
    lane (the plan's lane without one) in their own colour."""
    stops = list(stops)
    if ax is None:
        n = len(plan.rigs) * (2 if executed is not None else 1)
        _, ax = plt.subplots(figsize=(12, 1.0 + 0.55 * n))
    scale = 60.0 if minutes else 1.0
    yticks, ylabels = [], []
    y = 0.0
    runs = [("plan", plan)] + ([("executed", executed)] if executed is not None else [])
    for rp in reversed(plan.rigs):
        for name, p in reversed(runs):
            try:
                r = p.rig(rp.id)
            except KeyError:
                continue
            for kind, t0, t1 in rig_segments(instance, r):
                ax.broken_barh([(t0 / scale, (t1 - t0) / scale)], (y - 0.35, 0.7), facecolors=KIND_COLOURS[kind],
                               edgecolor="none", gid=f"gantt:{rp.id}:{name}:{kind}")
            if name == runs[-1][0]:
                for rig, t0, sec in stops:
                    if rig == rp.id:
                        ax.broken_barh([(t0 / scale, sec / scale)], (y - 0.35, 0.7), facecolors=KIND_COLOURS["stop"],
                                       edgecolor="black", linewidth=0.5, gid=f"gantt:{rp.id}:{name}:stop", zorder=3)
            if r.removed_at_s is not None:
                ax.plot([r.removed_at_s / scale], [y], marker="X", color="black", ms=9, gid=f"removed:{rp.id}")
            yticks.append(y)
            ylabels.append(f"{rp.id} {name}" if executed is not None else rp.id)
            y += 1.0
        y += 0.4
    ax.set_yticks(yticks, ylabels)
    ax.set_xlabel("time (min)" if minutes else "time (s)")
    handles = [Patch(facecolor=KIND_COLOURS[k], label=KIND_LABELS[k]) for k in KIND_COLOURS
               if k != "stop" or stops]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.18 if executed is None else -0.12),
              ncol=len(handles), fontsize=8, frameon=False)
    if title is None:
        title = f"{plan.instance}: plan" + (" against executed run" if executed is not None else "")
        if executed is not None:
            title += f" (TTC {plan.ttc_s / scale:.1f} -> {executed.ttc_s / scale:.1f} min)" if minutes else ""
    ax.set_title(title)
    ax.grid(axis="x", alpha=0.3)
    return ax
