"""Scenario draws and statistics on known inputs (no simulation)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from dp3_cp.errors import InputError
from dp3_cp.execute.contingency import Breakdown, Stop
from dp3_cp.instance import load_instance
from dp3_cp.plan import Activity, Move, Plan, RigPlan
from dp3_cp.robust.run import _measures, busy_s
from dp3_cp.robust.scenarios import ScenarioDurations, Uncertainty, draw, lognormal_params
from dp3_cp.robust.stats import format_table, percentiles, pick, plan_stats

from .conftest import ROOT


def _rec(seed, ttc, ok=True, replanned=False, critical="R1", idle=None, failure=None, plan=0):
    return {"plan": plan, "seed": seed, "ok": ok, "ttc_s": ttc if ok else None, "replanned": replanned,
            "idle_share": idle or {"R1": 0.1, "R2": 0.3}, "critical": critical if ok else None,
            "failure": failure}


def test_percentiles_and_plan_stats_on_known_runs():
    recs = [_rec(s, 1000.0 + 10.0 * s, replanned=s % 4 == 0, critical="R2" if s < 3 else "R1")
            for s in range(101)]
    recs.append(_rec(200, None, ok=False, failure="executed plan breaks 1 rule(s)"))
    st = plan_stats("p", 900.0, recs)
    assert (st.runs, st.ok) == (102, 101)
    assert st.mean_s == pytest.approx(1500.0)
    assert (st.p50_s, st.p90_s, st.p99_s) == pytest.approx((1500.0, 1900.0, 1990.0))
    assert percentiles([1.0, 2.0]) == pytest.approx([1.5, 1.9, 1.99])
    assert st.replan_share == pytest.approx(26 / 101)
    assert st.idle_share == pytest.approx({"R1": 0.1, "R2": 0.3})
    assert st.critical_counts == {"R1": 98, "R2": 3} and st.most_critical == "R1"
    assert st.failed == [(200, "executed plan breaks 1 rule(s)")]
    lines = format_table([st])
    assert any(line.startswith("FAILED p seed 200") for line in lines)


def test_pick_prefers_the_smallest_statistic_among_plans_without_failures():
    a = plan_stats("a", 900.0, [_rec(s, 1000.0 + s) for s in range(10)])
    b = plan_stats("b", 950.0, [_rec(s, 990.0 + s) for s in range(10)])
    c = plan_stats("c", 800.0, [_rec(s, 900.0) for s in range(9)] + [_rec(9, None, ok=False, failure="x")])
    assert pick([a, b, c], "p90") == 1
    assert pick([a, b, c], "nominal") == 0
    assert pick([c], "p90") is None
    empty = plan_stats("e", 1.0, [])
    assert empty.p90_s is None and empty.value("p90") == math.inf


def test_lognormal_parameters_give_the_stated_mean_and_cv():
    mu, sigma = lognormal_params(1.0, 0.2)
    x = np.random.default_rng(0).lognormal(mu, sigma, 200_000)
    assert x.mean() == pytest.approx(1.0, rel=0.01)
    assert x.std() / x.mean() == pytest.approx(0.2, rel=0.02)


def test_drilling_factor_per_hole_is_seeded_by_name_and_has_the_stated_spread():
    d = ScenarioDurations(7, 0.0, drill_cv=0.3, tram_cv=0.2)
    f = np.array([d.activity_s("R1", f"H{i}", "drill", 100.0) / 100.0 for i in range(1500)])
    assert f.mean() == pytest.approx(1.0, abs=0.03) and f.std() == pytest.approx(0.3, rel=0.15)
    # the same hole, another rig: the same rock; levelling stays nominal; tramming never faster
    assert d.activity_s("R2", "H5", "drill", 100.0) == d.activity_s("R1", "H5", "drill", 100.0)
    assert d.activity_s("R1", "H5", "level", 60.0) == 60.0
    trams = [d.tram_factor("R1", f"H{i}", "H0") for i in range(200)]
    assert min(trams) == 1.0 and max(trams) > 1.1
    assert ScenarioDurations(8, 0.0, 0.3).activity_s("R1", "H5", "drill", 100.0) != \
        d.activity_s("R1", "H5", "drill", 100.0)


def _plan_for(inst) -> Plan:
    rigs = tuple(RigPlan(r.id, (Activity("level", "T001", 0.0, 10.0), Activity("drill", "T001", 10.0, 3600.0)))
                 for r in inst.rigs)
    return Plan(inst.name, 3600.0, rigs)


def test_stops_and_breakdowns_follow_their_rates():
    inst = load_instance(ROOT / "instances" / "tiny8.json")
    plan = _plan_for(inst)
    unc = Uncertainty(stop_rate=2.0, stop_mean_s=300.0, breakdown_rate=0.5, horizon_factor=1.0)
    draws = [draw(inst, plan, s, unc) for s in range(300)]
    assert draw(inst, plan, 3, unc) == draws[3]
    stops = [c for d in draws for c in d.contingencies if isinstance(c, Stop)]
    breaks = [c for d in draws for c in d.contingencies if isinstance(c, Breakdown)]
    # 2 stops per rig-hour over one hour, 2 rigs, 300 runs: 1200 expected
    assert len(stops) == pytest.approx(1200, rel=0.1)
    assert np.mean([s.seconds for s in stops]) == pytest.approx(300.0, rel=0.15)
    assert all(0 <= s.t < 3600.0 for s in stops)
    # breakdown within the rig's work (1 h) with rate 0.5/h: 1 - exp(-0.5) of 600 rig-runs
    assert len(breaks) == pytest.approx(600 * (1 - math.exp(-0.5)), rel=0.12)
    assert all(b.t < 3600.0 for b in breaks)
    assert draw(inst, plan, 0, Uncertainty()).contingencies == ()


def test_uncertainty_check_names_the_option():
    with pytest.raises(InputError, match="--drill-cv"):
        Uncertainty(drill_cv=-0.1).check()
    with pytest.raises(InputError, match="--stop-mean"):
        Uncertainty(stop_mean_s=0.0).check()


def test_idle_share_and_critical_rig_of_an_executed_plan():
    path = np.array([[0, 0, 0, 0, 1], [10, 5, 0, 0, 1], [30, 5, 0, 0, 1], [40, 10, 0, 0, 1]], float)
    r1 = RigPlan("R1", (Move("start", "A", path), Activity("drill", "A", 40.0, 100.0)))
    r2 = RigPlan("R2", (Activity("drill", "B", 0.0, 50.0),))
    ex = Plan("x", 100.0, (r1, r2), executed=True)
    assert busy_s(r1.legs) == pytest.approx(80.0)  # 20 s of the move stand still
    idle, critical = _measures(ex)
    assert idle == pytest.approx({"R1": 0.2, "R2": 0.5})
    assert critical == "R1"
