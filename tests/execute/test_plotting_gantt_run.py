"""Gantt chart, TTC history and animation of a run."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from dp3_cp.execute.contingency import Delay, Stop  # noqa: E402
from dp3_cp.execute.run import RunSettings, simulate  # noqa: E402
from dp3_cp.plotting.animate import animate_run  # noqa: E402
from dp3_cp.plotting.gantt import plot_gantt, rig_segments  # noqa: E402
from dp3_cp.plotting.ttc import plot_ttc  # noqa: E402


@pytest.fixture
def run(crossing):
    inst, make = crossing
    plan = make()
    res = simulate(inst, plan, RunSettings(contingencies=(Delay("A", "A1", "drill", 120.0), Stop("A", 20.0, 30.0))))
    from dp3_cp.verify import verify
    assert verify(inst, res.executed) == []
    return inst, plan, res


def test_segments_cover_the_rig_timeline_and_find_the_waits(run):
    inst, plan, res = run
    segs = rig_segments(inst, plan.rig("B"))
    assert segs[0][0] == "wait" and segs[0][1] == 0.0   # B waits at its start in the plan
    for (_, _, e), (_, s, _) in zip(segs, segs[1:]):
        assert s == pytest.approx(e, abs=1e-6)            # no holes in the timeline
    ex = rig_segments(inst, res.executed.rig("A"))
    waits = [b - a for k, a, b in ex if k == "wait"]
    assert max(waits) == pytest.approx(30.0)              # the unplanned stop
    drill = [b - a for k, a, b in ex if k == "drill"]
    assert max(drill) == pytest.approx(600.0 + 120.0)


def test_gantt_planned_against_executed(run):
    inst, plan, res = run
    ax = plot_gantt(inst, plan, res.executed)
    gids = {c.get_gid() for c in ax.collections}
    for rig in ("A", "B"):
        for lane in ("plan", "executed"):
            assert f"gantt:{rig}:{lane}:drill" in gids and f"gantt:{rig}:{lane}:move" in gids
    assert "gantt:A:executed:wait" in gids
    assert len(ax.get_yticks()) == 4
    plt.close(ax.figure)


def test_ttc_plot_marks_contingencies(run):
    _, _, res = run
    fig, ax = plt.subplots()
    out = plot_ttc(res.history, ax, planned_ttc=res.planned_ttc, contingencies=res.contingency_log)
    assert out is ax
    assert len([l for l in ax.lines if l.get_gid() == "contingency"]) == len(res.contingency_log) == 2
    assert sorted(text.split()[0] for _, text in res.contingency_log) == ["delay", "stop"]
    (line,) = [l for l in ax.lines if l.get_gid() == "ttc"]
    assert line.get_ydata()[-1] == pytest.approx(res.final_ttc / 60.0)
    plt.close(fig)


def test_animation_writes_a_gif(run, tmp_path):
    inst, _, res = run
    out = tmp_path / "run.gif"
    anim = animate_run(inst, res.executed, out, step_s=400.0, fps=4)
    assert out.exists() and out.read_bytes()[:3] == b"GIF"
    assert anim is not None
    plt.close("all")
