"""Charts of ``dp3 bench compare``: time to the first plan per bench and solver, and the TTC ratio
CP-SAT / search against the bench size (matplotlib).

Both take the table rows of :mod:`dp3_cp.bench.compare` (dicts) and ``ax=None`` (a new figure)
and return the Axes; times in seconds.
"""
from __future__ import annotations

from typing import Sequence

import matplotlib.pyplot as plt
from matplotlib.axes import Axes


def plot_first_plan(rows: Sequence[dict], time_limit: float, ax: Axes | None = None) -> Axes:
    """Bars of the time to the first verified plan (s) per bench and solver; runs without a plan
    are drawn at the limit, hatched. Rows carry ``bench``, ``solver`` and ``first_s``."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    benches = list(dict.fromkeys(r["bench"] for r in rows))
    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    width = 0.8 / max(1, len(solvers))
    for j, s in enumerate(solvers):
        for i, b in enumerate(benches):
            r = next((r for r in rows if r["bench"] == b and r["solver"] == s), None)
            if r is None:
                continue
            got = r.get("first_s")
            h = got if got is not None else time_limit
            ax.bar(i + j * width, h, width, color=f"C{j}", hatch=None if got is not None else "//",
                   alpha=1.0 if got is not None else 0.4, label=s if i == 0 else None)
    ax.set_xticks([i + width * (len(solvers) - 1) / 2 for i in range(len(benches))], benches)
    ax.set_ylabel("time to first verified plan (s)")
    ax.set_title(f"search vs CP-SAT (hatched: no plan within {time_limit:g} s)")
    ax.legend()
    return ax


def plot_ttc_ratio(rows: Sequence[dict], ax: Axes | None = None, title: str | None = None) -> Axes:
    """TTC of CP-SAT / TTC of the search against the number of holes, one point per bench.

    Rows carry ``holes``, ``cp_ttc_s``, ``search_ttc_s`` and optionally ``bound_s`` (then the
    lower bound / search TTC is drawn too, the most any planner could gain over the search).
    Benches that only one solver planned are marked on the axes' lower (search only) or
    upper (CP-SAT only) edge."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    both = [r for r in rows if r.get("cp_ttc_s") and r.get("search_ttc_s")]
    ax.scatter([r["holes"] for r in both], [r["cp_ttc_s"] / r["search_ttc_s"] for r in both],
               color="C0", label="CP-SAT / search", zorder=3, gid="ratio")
    lb = [r for r in rows if r.get("bound_s") and r.get("search_ttc_s")]
    if lb:
        ax.scatter([r["holes"] for r in lb], [r["bound_s"] / r["search_ttc_s"] for r in lb], color="0.6",
                   marker="_", s=80, label="lower bound / search", zorder=2, gid="bound")
    ax.axhline(1.0, color="0.3", lw=0.8, ls="--")
    cp_only = [r["holes"] for r in rows if r.get("cp_ttc_s") and not r.get("search_ttc_s")]
    search_only = [r["holes"] for r in rows if r.get("search_ttc_s") and not r.get("cp_ttc_s")]
    trans = ax.get_xaxis_transform()
    if cp_only:
        ax.scatter(cp_only, [0.98] * len(cp_only), transform=trans, marker="^", color="C3",
                   label="only CP-SAT planned", clip_on=False, gid="cp-only")
    if search_only:
        ax.scatter(search_only, [0.02] * len(search_only), transform=trans, marker="v", color="C2",
                   label="only the search planned", clip_on=False, gid="search-only")
    ax.set_xlabel("holes")
    ax.set_ylabel("TTC ratio (below 1: CP-SAT faster to complete)")
    ax.set_title(title or "CP-SAT against the paper's search, same time limit")
    ax.legend(fontsize=8)
    return ax
