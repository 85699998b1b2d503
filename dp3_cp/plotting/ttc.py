"""The TTC estimate of a run over time, with the contingencies marked.

Input: the history ``[(t, ttc), ...]`` (s) a run records every tick (or reads
back from its CSV) and the contingencies ``[(t, text), ...]``. Their labels sit
in a band above the curve, each in the first row where it overlaps no other
label (measured on the figure's renderer), so none covers another or the curve.
"""
from __future__ import annotations

from typing import Iterable, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes


def plot_ttc(history: Sequence[tuple[float, float]], ax: Axes | None = None, *,
             planned_ttc: float | None = None, contingencies: Iterable[tuple[float, str]] = (),
             label: str = "TTC estimate", minutes: bool = True, title: str | None = None) -> Axes:
    """TTC estimate against plan time; dashed: the planned TTC; vertical lines: contingencies."""
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 4))
    scale = 60.0 if minutes else 1.0
    h = np.asarray(history, float).reshape(-1, 2)
    ax.plot(h[:, 0] / scale, h[:, 1] / scale, lw=1.5, label=label, gid="ttc")
    if planned_ttc is not None:
        ax.axhline(planned_ttc / scale, ls="--", color="grey", lw=1, label="planned TTC", gid="planned")
    _label_contingencies(ax, sorted(contingencies), scale)
    ax.set_xlabel("plan time (min)" if minutes else "plan time (s)")
    ax.set_ylabel("TTC (min)" if minutes else "TTC (s)")
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return ax


ROW_PT = 10.0  #: height of one row of contingency labels (points)


def _label_contingencies(ax: Axes, contingencies: list[tuple[float, str]], scale: float) -> None:
    """Vertical lines at the contingencies and their labels in non-overlapping rows above the data."""
    if not contingencies:
        return
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    trans = ax.get_xaxis_transform()  # x in data, y in axes fraction
    rows: list[list] = []  # per row, the display extents of its labels
    for t, text in contingencies:
        ax.axvline(t / scale, color="tab:red", lw=0.8, alpha=0.7, gid="contingency")
        for row, placed in enumerate(rows + [[]]):
            ann = ax.annotate(text, (t / scale, 1.0), xycoords=trans, xytext=(2, -3 - ROW_PT * row),
                              textcoords="offset points", fontsize=7, color="tab:red", va="top",
                              gid="contingency_label")
            box = ann.get_window_extent(renderer).expanded(1.02, 1.0)
            if not any(box.overlaps(b) for b in placed):
                if row == len(rows):
                    rows.append([])
                rows[row].append(box)
                break
            ann.remove()
    # room for the rows above the data: the top of the y range raised by the band's height
    band_px = (len(rows) * ROW_PT + 5.0) * fig.dpi / 72.0
    height_px = ax.get_window_extent(renderer).height
    lo, hi = ax.get_ylim()
    if band_px < 0.6 * height_px:
        ax.set_ylim(lo, lo + (hi - lo) / (1.0 - band_px / height_px))


def plot_delay_experiments(runs: Sequence, axes: Sequence[Axes] | None = None, *, delay_s: float | None = None,
                           title: str | None = None) -> Sequence[Axes]:
    """The delay experiments (:func:`dp3_cp.execute.experiments.delay_experiments`): left, the TTC
    estimate of every run over time; right, per run the increase (s) of each rig's park arrival and of
    the TTC, with the delay dashed. ``runs``: objects with ``label``, ``result.history``,
    ``rig_increase_s`` (rig -> s) and ``increase_s`` (s)."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(13, 4.5), gridspec_kw={"width_ratios": [3, 2]})
    ax_t, ax_b = axes
    for r in runs:
        plot_ttc(r.result.history, ax_t, label=f"{r.label}: {r.increase_s:+.0f} s")
    ax_t.set_title("TTC estimate per run")
    delayed = [r for r in runs if getattr(r, "delay", None) is not None]
    rigs = sorted({k for r in delayed for k in r.rig_increase_s})
    names = rigs + ["TTC"]
    width = 0.8 / max(1, len(names))
    x = np.arange(len(delayed))
    for k, name in enumerate(names):
        vals = [r.increase_s if name == "TTC" else r.rig_increase_s.get(name, 0.0) for r in delayed]
        ax_b.bar(x + (k - (len(names) - 1) / 2) * width, vals, width, label=name, gid=f"bar:{name}",
                 color="black" if name == "TTC" else None)
    if delay_s is not None:
        ax_b.axhline(delay_s, ls="--", color="tab:red", lw=1, label=f"delay {delay_s:g} s", gid="delay")
    ax_b.set_xticks(x)
    ax_b.set_xticklabels([r.label.replace(" (", "\n(") for r in delayed], fontsize=7)
    ax_b.set_ylabel("increase (s)")
    ax_b.set_title("park arrival and TTC increase")
    ax_b.grid(alpha=0.3, axis="y")
    ax_b.legend(fontsize=7)
    if title:
        ax_t.figure.suptitle(title)
    return axes
