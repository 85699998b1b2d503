"""Statistics of a plan's robust runs, from the plain-data records of :mod:`.run`.

Per plan (times in s): the nominal TTC (the plan file's), the mean and the
P50 / P90 / P99 of the executed TTC over the runs that passed the verifier
(``numpy.percentile``, linear interpolation), the share of those runs that
needed a re-plan, each rig's mean idle share, and how often each rig was the
critical one (parked last). Failed runs are counted and named (seed and
reason), never dropped silently. Nothing here reads a wall time, so the same
records give the same statistics wherever the runs were done.
"""
from __future__ import annotations

import collections
import math
from dataclasses import asdict, dataclass, field

import numpy as np

#: the statistics ``--pick`` can choose a plan by (all: smaller is better)
PICK_KEYS = ("mean", "p50", "p90", "p99", "nominal")


@dataclass
class PlanStats:
    """The statistics of one plan (see the module docstring); ``failed``: [(seed, reason)]."""

    label: str
    nominal_ttc_s: float
    runs: int
    ok: int
    mean_s: float | None
    p50_s: float | None
    p90_s: float | None
    p99_s: float | None
    replan_share: float | None
    idle_share: dict[str, float] = field(default_factory=dict)
    critical_counts: dict[str, int] = field(default_factory=dict)
    failed: list[tuple[int, str]] = field(default_factory=list)

    @property
    def most_critical(self) -> str | None:
        """The rig most often critical (ties: the first by id), None without a verified run."""
        if not self.critical_counts:
            return None
        return min(self.critical_counts, key=lambda r: (-self.critical_counts[r], r))

    def value(self, key: str) -> float:
        """The statistic ``key`` of :data:`PICK_KEYS` (s; inf when there is no verified run)."""
        v = self.nominal_ttc_s if key == "nominal" else getattr(self, f"{key}_s")
        return math.inf if v is None else float(v)

    def to_json(self) -> dict:
        out = asdict(self)
        out["failed"] = [{"seed": s, "reason": r} for s, r in self.failed]
        out["most_critical"] = self.most_critical
        return out


def percentiles(values: list[float], qs=(50, 90, 99)) -> list[float]:
    """The ``qs`` percentiles of ``values`` (linear interpolation between order statistics)."""
    return [float(v) for v in np.percentile(np.asarray(values, float), qs)]


def plan_stats(label: str, nominal_ttc_s: float, records: list[dict]) -> PlanStats:
    """The statistics of one plan's run records."""
    good = sorted((r for r in records if r["ok"]), key=lambda r: r["seed"])
    bad = sorted((r for r in records if not r["ok"]), key=lambda r: r["seed"])
    failed = [(int(r["seed"]), str(r["failure"])) for r in bad]
    if not good:
        return PlanStats(label, nominal_ttc_s, len(records), 0, None, None, None, None, None, failed=failed)
    ttc = [float(r["ttc_s"]) for r in good]
    p50, p90, p99 = percentiles(ttc)
    rigs = sorted({rig for r in good for rig in r["idle_share"]})
    idle = {rig: float(np.mean([r["idle_share"].get(rig, 0.0) for r in good])) for rig in rigs}
    crit = collections.Counter(r["critical"] for r in good if r["critical"] is not None)
    return PlanStats(label, nominal_ttc_s, len(records), len(good), float(np.mean(ttc)), p50, p90, p99,
                     sum(bool(r["replanned"]) for r in good) / len(good), idle,
                     dict(sorted(crit.items())), failed)


def pick(stats: list[PlanStats], key: str = "p90") -> int | None:
    """Index of the plan with the smallest ``key`` among those without a failed run (ties: the smaller
    nominal TTC, then the first); None when every plan had a failed run or no verified run."""
    ok = [i for i, s in enumerate(stats) if not s.failed and s.ok > 0]
    if not ok:
        return None
    return min(ok, key=lambda i: (stats[i].value(key), stats[i].nominal_ttc_s, i))


def format_table(stats: list[PlanStats]) -> list[str]:
    """The statistics as text lines, one plan per line (minutes), then the failed runs by name."""
    def m(v: float | None) -> str:
        return "-" if v is None else f"{v / 60.0:.1f}"
    head = f"{'plan':<28} {'nominal':>8} {'mean':>7} {'P50':>7} {'P90':>7} {'P99':>7} {'ok/runs':>8} " \
           f"{'re-plan':>7}  idle share per rig; most often critical"
    lines = [head + " (TTC in min)"]
    for s in stats:
        idle = " ".join(f"{r} {v:.0%}" for r, v in s.idle_share.items())
        rp = "-" if s.replan_share is None else f"{s.replan_share:.0%}"
        crit = s.most_critical or "-"
        if s.most_critical:
            crit += f" ({s.critical_counts[s.most_critical]}/{s.ok})"
        lines.append(f"{s.label[:28]:<28} {m(s.nominal_ttc_s):>8} {m(s.mean_s):>7} {m(s.p50_s):>7} "
                     f"{m(s.p90_s):>7} {m(s.p99_s):>7} {f'{s.ok}/{s.runs}':>8} {rp:>7}  {idle}; {crit}")
    for s in stats:
        for seed, why in s.failed:
            lines.append(f"FAILED {s.label} seed {seed}: {why}")
    return lines
