"""The paper's three delay experiments (section 7), on any plan.

One drilling delay of ``delay_s`` per run, each against the undelayed run:

1. rig 1, a hole of the first row it drills;
2. rig 1, the first hole it drills in another row (its second row);
3. the first hole of each other rig (rigs 2 and 3 in the paper), one run each.

Rows come from :func:`dp3_cp.topology.instance_rows` (K-means over the
directions of the neighbour graph's edges). The paper reports: run 1 raises the
TTC by more than the delay (the other rigs wait for rig 1's row change), run 2
by about the delay, run 3 not at all; what a given plan does depends on how its
rigs share space, which the returned numbers show.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..instance import Instance
from ..plan import Plan
from ..topology import instance_rows
from .contingency import Delay
from .run import RunResult, RunSettings, simulate


@dataclass
class DelayRun:
    """One run: what was delayed, the final TTC (s), its increase over the undelayed run (s)."""

    label: str
    delay: Delay | None
    result: RunResult
    ttc_s: float
    increase_s: float


def _row_of(instance: Instance) -> dict[str, int]:
    _, rows = instance_rows(instance)
    out: dict[str, int] = {}
    for k, row in enumerate(rows.rows):
        for h in row:
            out[h] = k
    return out


def pick_holes(instance: Instance, plan: Plan) -> list[tuple[str, str, str]]:
    """(label, rig, hole) of the delayed holes of the three experiments."""
    row = _row_of(instance)
    rig1 = plan.rigs[0]
    holes1 = rig1.drilled()
    first_row = row.get(holes1[0])
    # a hole in the middle of rig 1's first row (not its last: the row change comes after it)
    in_first = [h for h in holes1 if row.get(h) == first_row]
    second = next((h for h in holes1 if row.get(h) != first_row), None)
    picks = [("rig 1, first row", rig1.id, in_first[len(in_first) // 2])]
    if second is not None:
        picks.append(("rig 1, second row", rig1.id, second))
    for rp in plan.rigs[1:]:
        if rp.drilled():
            picks.append((f"{rp.id}, first hole", rp.id, rp.drilled()[0]))
    return picks


def delay_experiments(instance: Instance, plan: Plan, delay_s: float = 600.0, *, seed: int = 0,
                      noise: float = 0.0) -> list[DelayRun]:
    """The undelayed run, then one run per picked hole with its drilling delayed by ``delay_s`` s."""
    base = simulate(instance, plan, RunSettings(seed=seed, noise=noise, replan=False))
    runs = [DelayRun("no delay", None, base, base.final_ttc, 0.0)]
    for label, rig, hole in pick_holes(instance, plan):
        d = Delay(rig, hole, "drill", delay_s)
        res = simulate(instance, plan, RunSettings(seed=seed, noise=noise, contingencies=(d,), replan=False))
        runs.append(DelayRun(f"{label} ({hole})", d, res, res.final_ttc, res.final_ttc - base.final_ttc))
    return runs
