"""All the runs of a robust analysis, fanned out (:mod:`dp3_cp.fanout`), and their statistics.

Run ``k`` of every plan uses seed ``seed + k``: the plans of one analysis meet
the same rock at the same holes and the same stops and breakdowns of the same
rigs (common random numbers), so their differences are the plans', not the
luck of the draw. The bench, the plans and the options go to every worker
once; a work item is (plan index, seed).
"""
from __future__ import annotations

from ..fanout import MapResult, ProgressFn, map as fan_map
from ..instance import Instance
from ..plan import Plan
from .run import RunItem, RunOptions, run_one
from .stats import PlanStats, plan_stats


def items_for(n_plans: int, runs: int, seed: int) -> list[RunItem]:
    """The work items: ``runs`` seeds from ``seed`` for each of ``n_plans`` plans."""
    return [RunItem(p, seed + k) for p in range(n_plans) for k in range(runs)]


def lost_record(item: RunItem, error: str) -> dict:
    """The record of a run whose task failed after its retries (e.g. its worker died every time)."""
    return {"plan": item.plan, "seed": item.seed, "ok": False, "ttc_s": None, "planned_ttc_s": None,
            "replanned": False, "idle_share": {}, "critical": None, "failure": f"task lost: {error}",
            "violations": [], "contingencies": [], "wall_s": 0.0, "cpu_s": 0.0}


def run_all(instance: Instance, plans: list[Plan], items: list[RunItem], options: RunOptions, *,
            scheduler: str | None = None, workers: int | None = None, retries: int = 2,
            progress: ProgressFn | None = None) -> tuple[list[dict], MapResult]:
    """The records of every finished item (in item order; a failed task as a failed record) and the
    fan-out's result (interrupted, wall time, where it ran)."""
    res = fan_map(run_one, items, shared={"instance": instance, "plans": plans, "options": options},
                  scheduler=scheduler, workers=workers, retries=retries, progress=progress)
    records = []
    for i, item in enumerate(items):
        if res.done[i]:
            records.append(res.results[i])
        elif i in res.errors:
            records.append(lost_record(item, res.errors[i]))
    return records, res


def summarise(labels: list[str], plans: list[Plan], records: list[dict]) -> list[PlanStats]:
    """One :class:`PlanStats` per plan, from the records of its runs."""
    return [plan_stats(labels[p], plans[p].ttc_s, [r for r in records if r["plan"] == p])
            for p in range(len(plans))]


def comparable(records: list[dict]) -> list[dict]:
    """The records without their wall and CPU times, sorted by (plan, seed): equal wherever the runs were done."""
    return sorted(({k: v for k, v in r.items() if k not in ("wall_s", "cpu_s")} for r in records),
                  key=lambda r: (r["plan"], r["seed"]))
