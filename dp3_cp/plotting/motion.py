"""Pictures of motions: one transition with its sweep polygons, and the fan of
transitions out of one hole and heading.

:func:`plot_transition` draws the bench (via :func:`~.bench.plot_instance`),
the bit path (forward solid, reverse dashed, cusps as crosses), the sweep
polygons, footprints at both ends, the piles avoided (filled) and touched
(outlined). :func:`plot_fan` draws every feasible transition of a table (or of
direct queries) out of one endpoint, coloured by duration. Every function
takes ``ax=None`` and returns the Axes; artists carry a ``gid``.
"""
from __future__ import annotations

from typing import Iterable

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle, Polygon as MplPolygon

from ..geometry import footprint_corners
from ..instance import Instance
from ..motion.api import Endpoint, Transition
from .bench import plot_instance


def _runs(path: np.ndarray) -> list[tuple[np.ndarray, int]]:
    """Runs of stretches of one gear: (xy of their samples, gear)."""
    if len(path) < 2:
        return [(path[:, 1:3], int(path[0, 4]) if len(path) else 1)]
    g = path[:-1, 4]  # gear of the stretch from each sample to the next
    cuts = [0] + list(np.flatnonzero(np.diff(g) != 0) + 1) + [len(g)]
    return [(path[a:b + 1, 1:3], int(g[a])) for a, b in zip(cuts, cuts[1:])]


def plot_path(path: np.ndarray, ax: Axes, colour="C0", label: str | None = None, gid: str = "path") -> None:
    """A bit path: forward solid, reverse dashed, cusps as crosses."""
    first = True
    for xy, gear in _runs(path):
        ax.plot(xy[:, 0], xy[:, 1], "-" if gear > 0 else "--", color=colour, lw=1.4, gid=gid,
                label=label if first else None, zorder=7)
        first = False
    cusp = np.flatnonzero(np.diff(path[:, 4]) != 0) + 1
    if len(cusp):
        ax.plot(path[cusp, 1], path[cusp, 2], "x", color=colour, ms=7, mew=2, gid="cusp", zorder=8)


def _zoom(ax: Axes, polys, pad: float) -> None:
    ax.set_aspect("equal", adjustable="box")
    b = np.array([p.bounds for p in polys])
    ax.set_xlim(b[:, 0].min() - pad, b[:, 2].max() + pad)
    ax.set_ylim(b[:, 1].min() - pad, b[:, 3].max() + pad)


def plot_transition(instance: Instance, tr: Transition, rig_id: str, ax: Axes | None = None, *,
                    sweeps: bool = True, zoom: float | None = 15.0, title: str | None = None) -> Axes:
    """A transition on its bench: path, sweep polygons, end footprints, piles avoided and touched.

    ``zoom``: show only the sweeps' bounding box grown by this many metres (None: the whole bench).
    """
    ax = plot_instance(instance, ax, rigs=False, legend=False)
    model = instance.model_of(rig_id)
    if sweeps:
        for k, poly in enumerate(tr.sweeps):
            ax.add_patch(MplPolygon(np.asarray(poly.exterior.coords), closed=True, fc="C1", ec="C1", alpha=0.12,
                                    lw=0.6, gid="sweep", label="sweeps" if k == 0 else None, zorder=2))
    for row, style in ((tr.path[0], "-"), (tr.path[-1], "-")):
        c = footprint_corners(row[1:2], row[2:3], row[3:4], model)[0]
        ax.add_patch(MplPolygon(c, closed=True, fill=False, ec="black", ls=style, lw=1.0, gid="footprint",
                                zorder=6))
    for tid in sorted(tr.avoided):
        t = instance.target(tid)
        ax.add_patch(Circle((t.x, t.y), model.pile_radius, fc="#8b5a2b", ec="none", alpha=0.8, gid="pile_avoided",
                            zorder=5))
    for tid in sorted(tr.touches):
        t = instance.target(tid)
        ax.add_patch(Circle((t.x, t.y), model.pile_radius, fill=False, ec="red", lw=1.5, gid="pile_touched",
                            zorder=5))
    plot_path(tr.path, ax, label=f"{tr.family}: {tr.duration_s:.1f} s, {tr.length_m:.1f} m, {tr.cusps} cusps")
    ax.set_title(title or f"{_name(tr.origin)} -> {_name(tr.dest)}")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_aspect("equal")
    if zoom is not None and tr.sweeps:
        _zoom(ax, tr.sweeps, zoom)
    return ax


def plot_fan(instance: Instance, origin: Endpoint, transitions: Iterable[Transition], rig_id: str,
             ax: Axes | None = None, *, zoom: float | None = 10.0, title: str | None = None) -> Axes:
    """Every transition out of ``origin`` (those of ``transitions`` that start there), coloured by duration."""
    trs = [t for t in transitions if t.origin == origin]
    ax = plot_instance(instance, ax, rigs=False, legend=False)
    model = instance.model_of(rig_id)
    if trs:
        segs = [t.path[:, 1:3] for t in trs]
        dur = np.array([t.duration_s for t in trs])
        lc = LineCollection(segs, array=dur, cmap="viridis_r", lw=1.2, gid="fan", zorder=7)
        ax.add_collection(lc)
        plt.colorbar(lc, ax=ax, label="duration (s)", shrink=0.7)
        ends = np.array([t.path[-1, 1:4] for t in trs])
        ax.quiver(ends[:, 0], ends[:, 1], np.cos(ends[:, 2]), np.sin(ends[:, 2]), dur, cmap="viridis_r",
                  scale=30, width=0.004, gid="arrival", zorder=8)
    row = trs[0].path[0] if trs else None
    if row is not None:
        c = footprint_corners(row[1:2], row[2:3], row[3:4], model)[0]
        ax.add_patch(MplPolygon(c, closed=True, fill=False, ec="black", lw=1.2, gid="footprint", zorder=6))
    ax.set_title(title or f"{len(trs)} transitions out of {_name(origin)}")
    ax.set_aspect("equal")
    if zoom is not None and trs:
        _zoom(ax, [p for t in trs for p in t.sweeps], zoom)
    return ax


def _name(e: Endpoint) -> str:
    return f"{e.ref}:{e.heading}" if e.is_hole else f"{e.kind} {e.ref}"
