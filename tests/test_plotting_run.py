"""Pictures of a run: unplanned stops in the Gantt chart, TTC-history labels that do not overlap."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from dp3_cp.execute.contingency import Stop  # noqa: E402
from dp3_cp.instance import load_instance  # noqa: E402
from dp3_cp.plan import Activity, Plan, RigPlan  # noqa: E402
from dp3_cp.plotting.gantt import KIND_COLOURS, applied_stops, plot_gantt  # noqa: E402
from dp3_cp.plotting.ttc import plot_ttc  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _drill_plan(end_s: float) -> Plan:
    legs = (Activity("level", "T001", 0.0, 60.0), Activity("drill", "T001", 60.0, end_s - 45.0),
            Activity("delevel", "T001", end_s - 45.0, end_s))
    return Plan("tiny1", end_s, (RigPlan("R1", legs),), {"name": "hand-built"})


def test_gantt_draws_a_stop_in_its_own_colour_with_a_legend_entry(instances_dir):
    inst = load_instance(instances_dir / "tiny1.json")
    plan, executed = _drill_plan(705.0), _drill_plan(705.0 + 300.0)  # a 300 s stop while drilling
    stops = applied_stops(executed, [Stop("R1", 200.0, 300.0), Stop("R1", 5000.0, 60.0), Stop("R9", 1.0, 1.0)])
    assert stops == [("R1", 200.0, 300.0)]  # after the rig's end or of another rig: not drawn
    ax = plot_gantt(inst, plan, executed, stops=stops, minutes=False)
    (bar,) = [c for c in ax.collections if c.get_gid() == "gantt:R1:executed:stop"]
    (x0, _), (x1, _) = bar.get_paths()[0].vertices.min(axis=0), bar.get_paths()[0].vertices.max(axis=0)
    assert (x0, x1) == pytest.approx((200.0, 500.0))
    assert np.allclose(bar.get_facecolor()[0], matplotlib.colors.to_rgba(KIND_COLOURS["stop"]))
    assert KIND_COLOURS["stop"] not in {v for k, v in KIND_COLOURS.items() if k != "stop"}
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "unplanned stop" in labels
    assert "unplanned stop" not in [t.get_text() for t in plot_gantt(inst, plan, executed).get_legend().get_texts()]


def test_ttc_labels_do_not_overlap_each_other_or_the_curve():
    t = np.arange(0.0, 20000.0, 10.0)
    history = list(zip(t, 19000.0 + 0.1 * t))
    close = [(3000.0, "stop R2 900 s"), (3060.0, "stop R3 600 s"), (3100.0, "delay R3 T060 drill 600 s"),
             (3200.0, "breakdown R1"), (14800.0, "delay R1 T007 drill 1200 s"), (14850.0, "re-plan")]
    fig, ax = plt.subplots(figsize=(9, 4))
    plot_ttc(history, ax, planned_ttc=19000.0, contingencies=close)
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    labels = [a for a in ax.texts if a.get_gid() == "contingency_label"]
    assert sorted(a.get_text() for a in labels) == sorted(text for _, text in close)
    boxes = [a.get_window_extent(r) for a in labels]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b)
    (curve,) = [ln for ln in ax.lines if ln.get_gid() == "ttc"]
    top = ax.transData.transform((0.0, max(curve.get_ydata())))[1]
    assert min(b.y0 for b in boxes) > top  # the labels sit in a band above the curve
    assert max(b.y1 for b in boxes) <= ax.get_window_extent(r).y1 + 1
