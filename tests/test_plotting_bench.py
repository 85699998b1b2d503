"""Bench and plan maps: they draw, hold the expected artists, and ``dp3 plot`` writes images safely."""
from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Polygon as MplPolygon  # noqa: E402

from dp3_cp.cli.main import main  # noqa: E402
from dp3_cp.instance import load_instance  # noqa: E402
from dp3_cp.plan import Activity, Move, Plan, RigPlan, computed_ttc, save_plan  # noqa: E402
from dp3_cp.plotting import plot_instance, plot_plan  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def straight_move(origin: str, dest: str, waypoints: list[tuple[float, float]], gears: list[int], t0: float,
                  speed: float = 0.5, step: float = 0.5) -> Move:
    """A move along straight stretches between waypoints (gear per stretch), sampled every <= ``step`` m.
    The heading follows the stretch (reversed in reverse gear); the rig stops at each gear change."""
    rows = []
    t = t0
    for (a, b), gear in zip(zip(waypoints[:-1], waypoints[1:]), gears):
        d = math.dist(a, b)
        n = max(1, math.ceil(d / step))
        h = math.atan2(b[1] - a[1], b[0] - a[0]) + (math.pi if gear < 0 else 0.0)
        for k in range(n):
            f = k / n
            rows.append([t + f * d / speed, a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), h, gear])
        t += d / speed + 5.0
    rows.append([t - 5.0, *waypoints[-1], rows[-1][3], gears[-1]])
    return Move(origin, dest, np.array(rows))


def drill_legs(target: str, t0: float) -> list[Activity]:
    return [Activity("level", target, t0, t0 + 60), Activity("drill", target, t0 + 60, t0 + 660),
            Activity("delevel", target, t0 + 660, t0 + 705)]


@pytest.fixture(scope="module")
def tiny4(instances_dir):
    return load_instance(instances_dir / "tiny4.json")


@pytest.fixture(scope="module")
def plan4(tiny4):
    """R1 drills T002; R2 drills T004 then T003 (straight stretches, reverse out of every hole)."""
    r1s, r1p = tiny4.rig("R1").start, tiny4.rig("R1").park
    r2s, r2p = tiny4.rig("R2").start, tiny4.rig("R2").park
    m1 = straight_move("start", "T002", [(r1s.x, r1s.y), (16.0, 0.0)], [1], 0.0)
    a1 = drill_legs("T002", m1.t_end)
    m2 = straight_move("T002", "park", [(16.0, 0.0), (22.0, 0.0), (r1p.x, r1p.y)], [-1, 1], a1[-1].t_end)
    n1 = straight_move("start", "T004", [(r2s.x, r2s.y), (16.0, 14.0)], [1], 0.0)
    b1 = drill_legs("T004", n1.t_end)
    n2 = straight_move("T004", "T003", [(16.0, 14.0), (22.0, 14.0), (8.0, 24.0), (0.0, 14.0)], [-1, 1, 1],
                       b1[-1].t_end)
    b2 = drill_legs("T003", n2.t_end)
    n3 = straight_move("T003", "park", [(0.0, 14.0), (-6.0, 14.0), (r2p.x, r2p.y)], [-1, 1], b2[-1].t_end)
    rigs = (RigPlan("R1", (m1, *a1, m2)), RigPlan("R2", (n1, *b1, n2, *b2, n3)))
    return Plan("tiny4", computed_ttc(rigs), rigs, {"name": "hand-built"})


def lines_with(ax, prefix: str):
    return [ln for ln in ax.get_lines() if (ln.get_gid() or "").startswith(prefix)]


def test_plot_instance_artists(tiny4):
    ax = plot_instance(tiny4)
    holes = lines_with(ax, "hole")
    assert len(holes) == 1 and len(holes[0].get_xdata()) == 4
    patches = {p.get_gid() for p in ax.patches}
    assert "geofence" in patches
    fence = next(p for p in ax.patches if p.get_gid() == "geofence")
    assert np.allclose(fence.get_xy()[:4], np.array(tiny4.geofence))
    for r in tiny4.rigs:
        assert {f"start:{r.id}", f"park:{r.id}"} <= patches
    ids = [t for t in ax.texts if t.get_gid() == "hole_id"]
    assert sorted(t.get_text() for t in ids) == ["T001", "T002", "T003", "T004"]
    assert "tiny4" in ax.get_title() and "4 holes" in ax.get_title() and "2 rigs" in ax.get_title()
    assert ax.get_aspect() == 1.0
    assert ax.get_legend() is not None


def test_plot_instance_on_given_axes_with_obstacle_and_many_holes(instances_dir):
    inst = load_instance(instances_dir / "bench300.json")
    fig, ax = plt.subplots()
    assert plot_instance(inst, ax=ax) is ax
    assert len(lines_with(ax, "hole")[0].get_xdata()) == 300
    assert sum(p.get_gid() == "obstacle" for p in ax.patches) == 1
    assert not [t for t in ax.texts if t.get_gid() == "hole_id"]  # too many holes for labels
    assert sum((p.get_gid() or "").startswith("start:") for p in ax.patches) == 5


def test_plot_instance_shows_rules(instances_dir):
    ax = plot_instance(load_instance(instances_dir / "tiny_rules.json"))
    ring = lines_with(ax, "drill_last")
    assert len(ring) == 1 and list(ring[0].get_xdata()) == [16.0]
    assert len(lines_with(ax, "heading_rule")) == 2  # T002: 0 and 180 deg
    assert any("forbid: R2 not T001" in t.get_text() for t in ax.get_legend().get_texts())


def test_plot_plan_artists(tiny4, plan4):
    ax = plot_plan(tiny4, plan4)
    r1 = lines_with(ax, "path:R1:")
    r2 = lines_with(ax, "path:R2:")
    assert len(r1) == 3 and len(r2) == 5  # one line per run of constant gear
    assert [ln.get_linestyle() for ln in r1].count("--") == 1
    assert [ln.get_linestyle() for ln in r2].count("--") == 2
    assert all(ln.get_linestyle() == "--" for ln in lines_with(ax, "path:R2:reverse"))
    assert len({ln.get_color() for ln in r1}) == 1 and r1[0].get_color() != r2[0].get_color()
    rigs_at_holes = [p for p in ax.patches if (p.get_gid() or "").startswith("heading:")]
    assert len(rigs_at_holes) == 3  # one per hole reached
    order = {(t.get_gid(), t.get_text()): t.xy for t in ax.texts if (t.get_gid() or "").startswith("order:")}
    t3, t4 = tiny4.target("T003"), tiny4.target("T004")
    assert order == {("order:R1", "1"): (16.0, 0.0), ("order:R2", "1"): (t4.x, t4.y), ("order:R2", "2"): (t3.x, t3.y)}
    assert not [t for t in plot_plan(tiny4, plan4, order=False).texts if (t.get_gid() or "").startswith("order:")]
    cusps = lines_with(ax, "cusp:R2")
    assert sum(len(c.get_xdata()) for c in cusps) == 2  # T004 -> T003 and T003 -> park change gear once
    piles = [c for c in ax.collections if isinstance(c, PatchCollection) and c.get_gid() == "piles"]
    assert len(piles) == 1 and len(piles[0].get_paths()) == 3
    assert f"TTC {plan4.ttc_s:,.0f} s" in ax.get_title()
    assert any(isinstance(p, MplPolygon) and p.get_gid() == "geofence" for p in ax.patches)


def test_plot_plan_footprints_at_holes(tiny4, plan4):
    ax = plot_plan(tiny4, plan4, footprints=True)
    assert sum((p.get_gid() or "") == "footprint:R2" for p in ax.patches) == 2
    assert sum((p.get_gid() or "") == "footprint:R1" for p in ax.patches) == 1
    assert not any((p.get_gid() or "").startswith("footprint:") for p in plot_plan(tiny4, plan4).patches)


def test_plot_plan_rig_shape_points_where_the_rig_faces(tiny4, plan4):
    """The shape at a hole is the rig: its nose on the hole, its body behind along the rig's heading
    (not the travel direction: R2 reverses from T004 to T003 and faces away from it)."""
    ax = plot_plan(tiny4, plan4, arrow_length=5.0)
    for rig, k in (("R1", 0), ("R2", 1)):
        shapes = [p for p in ax.patches if p.get_gid() == f"heading:{rig}"]
        end = plan4.rig(rig).moves()[k].path[-1]
        xy = shapes[k].get_xy()
        nose = xy[2]
        assert np.allclose(nose, end[1:3])
        rear = (xy[0] + xy[4]) / 2
        assert np.allclose(nose - rear, 5.0 * np.array([math.cos(end[3]), math.sin(end[3])]))


# -- the command ------------------------------------------------------------------------

PNG = b"\x89PNG\r\n\x1a\n"


def test_cli_plots_bench_and_plan(tmp_path, instances_dir, plan4):
    out = tmp_path / "bench.png"
    assert main(["plot", str(instances_dir / "tiny4.json"), "-o", str(out), "--dpi", "40"]) == 0
    assert out.read_bytes().startswith(PNG)
    plan_file = tmp_path / "plan.json"
    save_plan(plan4, plan_file)
    out2 = tmp_path / "plan.png"
    assert main(["plot", str(instances_dir / "tiny4.json"), str(plan_file), "-o", str(out2), "--dpi", "40",
                 "--footprints"]) == 0
    assert out2.read_bytes().startswith(PNG)


def test_cli_never_overwrites_without_force(tmp_path, instances_dir, capsys):
    out = tmp_path / "b.png"
    out.write_bytes(b"mine")
    assert main(["plot", str(instances_dir / "tiny1.json"), "-o", str(out), "--dpi", "40"]) == 5
    assert out.read_bytes() == b"mine"
    assert "--force" in capsys.readouterr().err
    assert main(["plot", str(instances_dir / "tiny1.json"), "-o", str(out), "--dpi", "40", "--force"]) == 0
    assert out.read_bytes().startswith(PNG)


def test_cli_invalid_files_exit_2(tmp_path, instances_dir, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["plot", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    assert "bad.json" in capsys.readouterr().err
    plan = tmp_path / "plan.json"
    plan.write_text('{"format": "dp3-plan/1", "instance": "tiny1", "ttc_s": "soon", "rigs": []}')
    assert main(["plot", str(instances_dir / "tiny1.json"), str(plan), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "plan.json: ttc_s: expected a number" in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()
