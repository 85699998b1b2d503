"""``dp3 path`` and the motion pictures."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from dp3_cp.cli.main import main  # noqa: E402
from dp3_cp.instance import load_instance  # noqa: E402
from dp3_cp.motion.api import Endpoint  # noqa: E402
from dp3_cp.motion.oracle import Oracle  # noqa: E402
from dp3_cp.plotting.motion import plot_fan, plot_transition  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TINY = str(ROOT / "instances" / "tiny2_row.json")


def test_path_prints_the_motion(capsys):
    assert main(["path", TINY, "--from", "T002:0", "--to", "T001:0"]) == 0
    out = capsys.readouterr().out
    assert "duration 32.0 s" in out and "cusps 0" in out and "touches piles of: none" in out
    assert "manoeuvre: back out of the hole, then " in out and "sls" not in out


def test_path_with_degrees_piles_and_picture(capsys, tmp_path):
    png = tmp_path / "m.png"
    assert main(["path", TINY, "--from", "start:R1", "--to", "T001:135d", "--piles", "T002", "-o", str(png)]) == 0
    out = capsys.readouterr().out
    assert "avoids piles of: T002" in out and png.stat().st_size > 1000
    assert main(["path", TINY, "--from", "start:R1", "--to", "T001:135d", "-o", str(png)]) == 5  # exists


def test_path_reports_why_none_exists(capsys):
    # facing east on the first hole: the own pile is ahead, the next hole straight ahead is unreachable
    assert main(["path", TINY, "--from", "T001:0", "--to", "T002:0"]) == 3
    assert "no path from T001:0 to T002:0" in capsys.readouterr().out


def test_path_bad_input_is_a_clear_error(capsys):
    assert main(["path", TINY, "--from", "T001:9", "--to", "T002:0"]) == 2
    assert "--from: expected a heading index 0..7" in capsys.readouterr().err
    assert main(["path", TINY, "--from", "T404:0", "--to", "T002:0"]) == 2
    assert "unknown hole 'T404'" in capsys.readouterr().err
    assert main(["path", TINY, "--from", "T001:0", "--to", "T002:0", "--piles", "X1"]) == 2
    assert main(["path", TINY, "--from", "T001:0"]) == 2


def test_fan_lists_transitions(capsys):
    assert main(["path", TINY, "--from", "T002:0", "--fan"]) == 0
    out = capsys.readouterr().out
    assert "-> T001:0: 32.0 s, 0 cusps, back out of the hole, then drive in reverse on a spiral-line-spiral curve" in out


def test_pictures_carry_their_artists():
    inst = load_instance(TINY)
    o = Oracle(inst)
    tr = o.transition("R1", Endpoint.hole("T002", 4), Endpoint.park("R1"))
    ax = plot_transition(inst, tr, "R1")
    gids = {a.get_gid() for a in ax.get_children()}
    assert {"sweep", "footprint", "path"} <= gids
    assert sum(1 for a in ax.patches if a.get_gid() == "sweep") == len(tr.sweeps)
    plt.close(ax.figure)
    fan = o.fan("R1", Endpoint.hole("T002", 4))
    ax = plot_fan(inst, Endpoint.hole("T002", 4), fan, "R1")
    assert fan and any(a.get_gid() == "fan" for a in ax.get_children())
    plt.close(ax.figure)
