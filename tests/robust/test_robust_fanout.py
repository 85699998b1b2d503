"""Robust runs fanned out on a real Dask LocalCluster (2 worker processes on 127.0.0.1): the same records as
serially for the same seeds, a worker that dies mid-run loses no run; retries of the serial map. (A plan that
breaks a rule: test_robust_cli.py.)"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import cloudpickle
import pytest

from dp3_cp import fanout
from dp3_cp.robust.run import RunItem, RunOptions, run_one
from dp3_cp.robust.scenarios import Uncertainty
from dp3_cp.robust.stats import plan_stats
from dp3_cp.robust.sweep import comparable, items_for, run_all

# the helpers below travel to the workers by value (this test module is not importable there by name)
cloudpickle.register_pickle_by_value(sys.modules[__name__])

OPTIONS = RunOptions(Uncertainty(drill_cv=0.2, tram_cv=0.1, stop_rate=0.5, stop_mean_s=300.0))


@pytest.fixture(scope="module")
def serial(tiny8):
    inst, plan = tiny8
    records, res = run_all(inst, [plan], items_for(1, 4, 10), OPTIONS, workers=1)
    assert res.where == "serial" and res.n_done == 4 and not res.errors
    return records


def test_local_cluster_gives_the_serial_records(tiny8, serial):
    inst, plan = tiny8
    records, res = run_all(inst, [plan], items_for(1, 4, 10), OPTIONS, workers=2)
    assert res.where == "local Dask cluster (2 processes)"
    assert comparable(records) == comparable(serial)
    assert all(r["ok"] for r in records), [r["failure"] for r in records]
    # the draws matter: the runs differ from each other and from the nominal TTC
    ttcs = {r["ttc_s"] for r in records}
    assert len(ttcs) == 4 and min(ttcs) != pytest.approx(plan.ttc_s, abs=1.0)
    st = plan_stats("tiny8", plan.ttc_s, records)
    assert st == plan_stats("tiny8", plan.ttc_s, serial)


def chaos(item: RunItem, *, marker: str, **shared) -> dict:
    """run_one, except that the first worker to run seed 11 dies mid-run (its process exits) and the first
    try of seed 12 raises."""
    flag = Path(marker) / f"tried-{item.seed}"
    first = not flag.exists()
    flag.write_text(str(os.getpid()))
    if item.seed == 11 and first:
        os._exit(1)
    if item.seed == 12 and first:
        raise RuntimeError("transient")
    return run_one(item, **shared)


def test_a_worker_killed_mid_run_or_a_raising_task_loses_no_run(tiny8, serial, tmp_path):
    inst, plan = tiny8
    res = fanout.map(chaos, items_for(1, 3, 10), shared={"instance": inst, "plans": [plan], "options": OPTIONS,
                                                         "marker": str(tmp_path)}, workers=2, retries=1)
    assert (tmp_path / "tried-11").exists() and (tmp_path / "tried-12").exists()
    assert res.n_done == 3 and not res.errors, res.errors
    assert comparable(res.results) == comparable(serial[:3])


def profiling(x: int, *, workers: int, key: str) -> tuple[bool, int, str]:
    """Whether Dask's statistical profiler is on where this runs, and the shared values it got."""
    import dask
    return bool(dask.config.get("distributed.worker.profile.enabled")), workers, key


def test_local_workers_run_without_the_statistical_profiler():
    """The local cluster's workers do not sample every task's stack (about 7 % of a run's CPU); shared
    values named like Client.submit's own keywords (workers, key) reach the task as they are."""
    res = fanout.map(profiling, range(2), shared={"workers": 3, "key": "k"}, workers=2)
    assert res.where.startswith("local Dask cluster") and res.n_done == 2, res.errors
    assert res.results == [(False, 3, "k"), (False, 3, "k")]


def flaky(x: int, *, marker: str) -> int:
    """Raises on the first call for x == 3, always for x == 5; else squares."""
    flag = Path(marker) / f"tried-{x}"
    if x == 3 and not flag.exists():
        flag.write_text("1")
        raise RuntimeError("transient")
    if x == 5:
        raise ValueError("always")
    return x * x


def test_serial_map_retries_and_reports_what_still_fails(tmp_path):
    res = fanout.map(flaky, range(7), shared={"marker": str(tmp_path)}, workers=1, retries=1)
    assert res.results[:5] == [0, 1, 4, 9, 16] and res.results[6] == 36
    assert res.done == [True] * 5 + [False, True]
    assert list(res.errors) == [5] and "ValueError: always" in res.errors[5]
    assert fanout.map(flaky, [], workers=1).results == []
