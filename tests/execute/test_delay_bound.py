"""With the plan's orders kept, delaying one activity by d raises the TTC by at most d: a property
test over small random plans, through the real plan-to-STN code and the simulator (the statement is
in the docstring of dp3_cp.execute.experiments)."""
from __future__ import annotations

from dataclasses import replace

from hypothesis import HealthCheck, given, settings, strategies as st

from dp3_cp.execute.contingency import Delay
from dp3_cp.execute.experiments import stn_increase
from dp3_cp.execute.plan_stn import build_plan_stn
from dp3_cp.execute.run import RunSettings, simulate
from dp3_cp.verify import verify

KINDS = ("level", "drill", "delevel")


@st.composite
def plans(draw, b):
    """A crossing bench (B's hole far from or next to A's way to park, B starting when A has parked
    or up to 900 s later) or the lanes bench, with random hole depths (4-30 m)."""
    which = draw(st.sampled_from(["crossing", "crossing_near", "lanes"]))
    inst = b["lanes_instance"]() if which == "lanes" else \
        b["crossing_instance"](-3.5 if which == "crossing_near" else -20.0)
    depths = draw(st.lists(st.floats(4.0, 30.0), min_size=len(inst.targets), max_size=len(inst.targets)))
    inst = replace(inst, targets=tuple(replace(t, depth=d) for t, d in zip(inst.targets, depths)))
    if which == "lanes":
        return inst, b["lanes_plan"](inst)
    a_park = b["crossing_plan"](inst).rig("A").legs[-1].t_end
    return inst, b["crossing_plan"](inst, a_park + 1.0 + draw(st.floats(0.0, 900.0)))


@given(st.data())
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_one_delay_of_d_raises_the_stn_estimate_by_at_most_d(builders, data):
    inst, plan = data.draw(plans(builders))
    pstn = build_plan_stn(inst, plan)
    rp = data.draw(st.sampled_from([rp for rp in plan.rigs if rp.drilled()]))
    hole = data.draw(st.sampled_from(rp.drilled()))
    d = data.draw(st.floats(1.0, 3000.0))
    inc = stn_increase(pstn, Delay(rp.id, hole, data.draw(st.sampled_from(KINDS)), d))
    for key, v in inc.items():
        assert -1e-6 <= v <= d + 1e-6, (key, v, d)
    # no wait in these plans follows an activity of its own rig: the delayed rig's park arrival
    # moves by the whole delay (not vacuous: a delay that does not propagate would fail here)
    assert abs(inc[rp.id] - d) <= 1e-6
    # the TTC is the latest park arrival: it moves no more than the one that moved most
    assert inc["ttc"] <= max(inc[r.id] for r in plan.rigs) + 1e-6


@given(st.data())
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_one_delay_of_d_raises_the_simulated_ttc_by_at_most_d(builders, data):
    inst, plan = data.draw(plans(builders))
    rp = data.draw(st.sampled_from([rp for rp in plan.rigs if rp.drilled()]))
    d = Delay(rp.id, data.draw(st.sampled_from(rp.drilled())), data.draw(st.sampled_from(KINDS)),
              data.draw(st.floats(1.0, 1500.0)))
    base = simulate(inst, plan, RunSettings(replan=False))
    late = simulate(inst, plan, RunSettings(replan=False, contingencies=(d,)))
    # the 1 Hz clock rounds each wait up to the next tick: at most one second per wait on the way
    assert base.final_ttc - 1e-6 <= late.final_ttc <= base.final_ttc + d.seconds + 2.0
    assert verify(inst, base.executed) == [] and verify(inst, late.executed) == []


def test_the_per_run_check_flags_an_increase_beyond_the_delay():
    """DelayRun.within_delay: the STN's prediction must not exceed the delay, the simulated increase
    not by more than the 1 Hz rounding (2 s); DelayRun.moved keeps the rigs that moved past 1 s."""
    from dp3_cp.execute.experiments import DelayRun

    d = Delay("A", "A1", "drill", 100.0)

    def run(inc: float, predicted: float) -> DelayRun:
        return DelayRun("x", d, None, 0.0, inc, {"A": inc, "B": 0.5}, {"ttc": predicted})
    assert run(100.0, 100.0).within_delay and run(101.9, 99.0).within_delay
    assert not run(102.5, 100.0).within_delay       # simulated increase past the delay and rounding
    assert not run(50.0, 100.1).within_delay        # STN prediction past the delay
    assert DelayRun("none", None, None, 0.0, 5000.0).within_delay
    assert run(100.0, 100.0).moved() == {"A": 100.0}
