"""The TTC estimate of a run over time, with the contingencies marked.

Input: the history ``[(t, ttc), ...]`` (s) a run records every tick (or reads
back from its CSV) and the contingencies ``[(t, text), ...]``.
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
    ymax = max(h[:, 1].max() if len(h) else 0.0, planned_ttc or 0.0) / scale
    for k, (t, text) in enumerate(contingencies):
        ax.axvline(t / scale, color="tab:red", lw=0.8, alpha=0.7, gid="contingency")
        ax.annotate(text, (t / scale, ymax), xytext=(2, -10 - 10 * (k % 3)), textcoords="offset points",
                    fontsize=7, color="tab:red", rotation=0)
    ax.set_xlabel("plan time (min)" if minutes else "plan time (s)")
    ax.set_ylabel("TTC (min)" if minutes else "TTC (s)")
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return ax
