"""The paper's three delay experiments (section 7), on any plan.

One drilling delay of ``delay_s`` per run, each against the undelayed run:

1. rig 1, a hole of the first row it drills, chosen where the delay reaches
   the other rigs: among rig 1's first-row holes, the one whose delay the
   plan's STN propagates furthest into the other rigs' park arrivals (through
   the coordination precedences, e.g. rig 1's row change before another
   rig's use of the same area); the middle one when none reaches them;
2. rig 1, the first hole it drills in another row (its second row);
3. the first hole of each other rig (rigs 2 and 3 in the paper), one run each.

Rows come from :func:`dp3_cp.topology.instance_rows` (K-means over the
directions of the neighbour graph's edges). Each run records the TTC increase
and each rig's park arrival increase (s), measured in the simulator, beside
what the STN predicts before running (:func:`stn_increase`).

The paper reports: run 1 raises the TTC "drastically" (the other rigs wait
for rig 1's row change), run 2 by about the delay, run 3 not at all.

**What this executive can show, and checks.** It keeps the plan's orders (who
passes a shared area first, which motion ends before a pile appears) and
starts every interval at its earliest time, so the times are the longest paths
from the origin in the plan's STN. Delaying one activity by ``d`` makes one
constraint ``d`` longer; a consistent network's longest path uses it at most
once, so **no time point, hence no park arrival and not the TTC, moves by more
than ``d``** (plus the 1 Hz clock's rounding of waits in a simulated run). A
TTC increase beyond the delay (the paper's run 1) needs the rigs' order in a
shared area to be re-decided online, which this executive does not do. What
run 1 shows beyond run 2 is *who* moves: the other rigs' park arrivals move
with rig 1's (:attr:`DelayRun.moved`); in run 2 only rig 1's does.
:attr:`DelayRun.within_delay` checks the bound on every run (the STN's
prediction exactly, the simulated increase within 2 s), and the property is
tested on random networks (``tests/test_stn_delay_bound.py``) and random small
plans through the plan-to-STN code and the simulator
(``tests/execute/test_delay_bound.py``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..instance import Instance
from ..plan import Plan
from ..topology import instance_rows
from .contingency import Delay
from .plan_stn import PlanSTN, build_plan_stn
from .run import RunResult, RunSettings, simulate


@dataclass
class DelayRun:
    """One run: what was delayed, the final TTC (s) and its increase over the undelayed run (s),
    each rig's park arrival increase (s, measured), and the STN's prediction (rig -> s, "ttc" -> s)."""

    label: str
    delay: Delay | None
    result: RunResult
    ttc_s: float
    increase_s: float
    rig_increase_s: dict[str, float] = field(default_factory=dict)
    predicted_s: dict[str, float] = field(default_factory=dict)

    def moved(self, tol_s: float = 1.0) -> dict[str, float]:
        """The rigs whose park arrival moved by more than ``tol_s`` (s; the 1 Hz clock), with the increase (s)."""
        return {r: v for r, v in self.rig_increase_s.items() if abs(v) > tol_s}

    @property
    def within_delay(self) -> bool:
        """The bound of the module docstring holds: the STN predicts a TTC increase of at most the delay,
        and the simulated one is at most the delay plus 2 s of clock rounding (True without a delay)."""
        if self.delay is None:
            return True
        d = self.delay.seconds
        return self.predicted_s.get("ttc", 0.0) <= d + 1e-6 and self.increase_s <= d + 2.0


def _row_of(instance: Instance) -> dict[str, int]:
    _, rows = instance_rows(instance)
    out: dict[str, int] = {}
    for k, row in enumerate(rows.rows):
        for h in row:
            out[h] = k
    return out


def stn_increase(pstn: PlanSTN, delay: Delay) -> dict[str, float]:
    """What the plan's STN predicts for ``delay``: each rig's park arrival and the TTC (key ``"ttc"``)
    increase (s) when the delayed activity's minimum duration grows by ``delay.seconds``."""
    tl = pstn.rigs[delay.rig]
    k = next(iv.index for iv in tl.intervals if iv.kind == delay.kind and iv.target == delay.hole)
    stn = pstn.stn.copy()
    before = {r: stn.earliest(t.final_point) for r, t in pstn.rigs.items()}
    ttc0 = stn.earliest(pstn.ttc_point)
    stn.tighten(tl.chain[k], lb=stn.constraint(tl.chain[k]).lb + delay.seconds)
    out = {r: stn.earliest(t.final_point) - before[r] for r, t in pstn.rigs.items()}
    out["ttc"] = stn.earliest(pstn.ttc_point) - ttc0
    return out


def pick_holes(instance: Instance, plan: Plan, delay_s: float = 600.0,
               pstn: PlanSTN | None = None) -> list[tuple[str, str, str]]:
    """(label, rig, hole) of the delayed holes of the three experiments (see the module docstring)."""
    row = _row_of(instance)
    pstn = pstn or build_plan_stn(instance, plan)
    rig1 = plan.rigs[0]
    holes1 = rig1.drilled()
    first_row = row.get(holes1[0])
    in_first = []
    for h in holes1:  # the holes drilled before rig 1 first leaves its first row
        if row.get(h) != first_row:
            break
        in_first.append(h)
    others = [rp.id for rp in plan.rigs[1:]]

    def reach(h: str) -> float:
        inc = stn_increase(pstn, Delay(rig1.id, h, "drill", delay_s))
        return sum(inc[r] for r in others)

    scores = [reach(h) for h in in_first]
    best = max(range(len(in_first)), key=lambda i: (scores[i], -i)) if in_first else None
    if best is not None and scores[best] > 1e-6:
        picks = [("rig 1, first row", rig1.id, in_first[best])]
    else:
        picks = [("rig 1, first row (reaches no other rig)", rig1.id, in_first[len(in_first) // 2])]
    second = next((h for h in holes1[len(in_first):] if row.get(h) != first_row), None)
    if second is not None:
        picks.append(("rig 1, second row", rig1.id, second))
    for rp in plan.rigs[1:]:
        if rp.drilled():
            picks.append((f"{rp.id}, first hole", rp.id, rp.drilled()[0]))
    return picks


def _arrivals(plan: Plan) -> dict[str, float]:
    return {rp.id: rp.t_end for rp in plan.rigs}


def delay_experiments(instance: Instance, plan: Plan, delay_s: float = 600.0, *, seed: int = 0,
                      noise: float = 0.0) -> list[DelayRun]:
    """The undelayed run, then one run per picked hole with its drilling delayed by ``delay_s`` s."""
    pstn = build_plan_stn(instance, plan)
    base = simulate(instance, plan, RunSettings(seed=seed, noise=noise, replan=False))
    arr0 = _arrivals(base.executed)
    runs = [DelayRun("no delay", None, base, base.final_ttc, 0.0, {r: 0.0 for r in arr0}, {})]
    for label, rig, hole in pick_holes(instance, plan, delay_s, pstn):
        d = Delay(rig, hole, "drill", delay_s)
        res = simulate(instance, plan, RunSettings(seed=seed, noise=noise, contingencies=(d,), replan=False))
        arr = _arrivals(res.executed)
        runs.append(DelayRun(f"{label} ({hole})", d, res, res.final_ttc, res.final_ttc - base.final_ttc,
                             {r: arr[r] - arr0[r] for r in arr0}, stn_increase(pstn, d)))
    return runs
