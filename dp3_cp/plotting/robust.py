"""The spread of executed TTCs of several plans: histograms or empirical CDFs, overlaid (minutes)."""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np


def plot_robust(samples: Mapping[str, Sequence[float]], nominal: Mapping[str, float] | None = None,
                kind: str = "cdf", ax=None, title: str | None = None):
    """Draw each plan's executed TTCs (s; shown in minutes) as an empirical CDF (``kind="cdf"``, with its
    P90 marked) or a histogram (``kind="hist"``, shared bins), and each plan's nominal TTC as a dashed
    line of the same colour. Returns the axes."""
    import matplotlib.pyplot as plt

    if kind not in ("cdf", "hist"):
        raise ValueError(f"kind: expected 'cdf' or 'hist', got {kind!r}")
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    nominal = nominal or {}
    filled = {k: np.asarray(v, float) / 60.0 for k, v in samples.items() if len(v)}
    allv = np.concatenate(list(filled.values())) if filled else np.zeros(0)
    bins = np.histogram_bin_edges(allv, bins=min(30, max(5, len(allv) // 10))) if len(allv) else 10
    for k, (label, v) in enumerate(filled.items()):
        colour = f"C{k % 10}"
        if kind == "cdf":
            xs = np.concatenate([[v.min()], np.sort(v)])
            ys = np.arange(0, len(v) + 1) / len(v)
            ax.step(xs, ys, where="post", color=colour, label=label, gid=f"cdf:{label}")
            p90 = float(np.percentile(v, 90))
            ax.plot([p90], [0.9], "o", color=colour, gid=f"p90:{label}")
        else:
            ax.hist(v, bins=bins, histtype="step", color=colour, label=label, gid=f"hist:{label}")
        if label in nominal:
            ax.axvline(nominal[label] / 60.0, color=colour, ls="--", lw=1, gid=f"nominal:{label}")
    if kind == "cdf":
        ax.axhline(0.9, color="0.6", lw=0.8, ls=":")
        ax.set_ylabel("share of runs with TTC <= x")
        ax.set_ylim(0, 1.02)
    else:
        ax.set_ylabel("runs")
    ax.set_xlabel("executed TTC (min); dashed: nominal")
    if title:
        ax.set_title(title)
    if filled:
        ax.legend(fontsize="small")
    return ax
