"""``dp3 robust`` and ``dp3 bench robust`` end to end (serial, two runs): table, report, plot, pick, exit codes;
the plotting function on known samples."""
from __future__ import annotations

import csv
import json

import matplotlib

matplotlib.use("Agg")

from dp3_cp.cli.main import main
from dp3_cp.instance import save_instance
from dp3_cp.plan import load_plan, save_plan
from dp3_cp.plotting.robust import plot_robust
from dp3_cp.verify import verify

from .conftest import broken


def _files(tmp_path, tiny8):
    inst, plan = tiny8
    ipath, good, bad = tmp_path / "tiny8.json", tmp_path / "good.json", tmp_path / "bad.json"
    save_instance(inst, ipath)
    save_plan(plan, good)
    save_plan(broken(plan), bad)
    return str(ipath), str(good), str(bad)


def test_robust_cli_report_plot_pick_and_exit_codes(tmp_path, tiny8, capsys):
    ipath, good, bad = _files(tmp_path, tiny8)
    rep, png, best = tmp_path / "r.json", tmp_path / "r.png", tmp_path / "best.json"
    args = ["robust", ipath, good, bad, "--runs", "1", "--seed", "5", "--drill-cv", "0.2", "--workers", "1",
            "--report", str(rep), "--plot", str(png), "--pick", "p90", "-o", str(best), "-q"]
    assert main(args) == 1  # the broken plan's runs fail
    out = capsys.readouterr()
    assert "FAILED bad seed 5: executed plan breaks" in out.out and "picked good" in out.out
    doc = json.loads(rep.read_text())
    assert doc["format"] == "dp3-robust/1" and len(doc["records"]) == 2
    good_stats, bad_stats = doc["plans"]
    assert good_stats["ok"] == 1 and good_stats["p90_s"] == doc["records"][0]["ttc_s"]
    assert bad_stats["ok"] == 0 and [f["seed"] for f in bad_stats["failed"]] == [5]
    assert doc["records"][1]["violations"]  # the rules it broke, named
    assert png.stat().st_size > 0
    inst, plan = tiny8
    assert verify(inst, load_plan(best)) == [] and load_plan(best).ttc_s == plan.ttc_s
    # outputs exist: refused without --force (exit 5) before any run
    assert main(args) == 5
    csv_path = tmp_path / "r.csv"
    assert main(["robust", ipath, good, "--runs", "1", "--workers", "1", "--report", str(csv_path), "-q"]) == 0
    rows = list(csv.DictReader(csv_path.open()))
    assert len(rows) == 1 and rows[0]["plan"] == "good" and float(rows[0]["p90_s"]) > 0


def test_robust_cli_bad_input_exits_2(tmp_path, tiny8, capsys):
    ipath, good, _ = _files(tmp_path, tiny8)
    assert main(["robust", ipath, good, "--drill-cv", "-0.2"]) == 2
    assert "--drill-cv" in capsys.readouterr().err
    assert main(["robust", ipath, good, "--runs", "0"]) == 2
    assert main(["robust", ipath, good, "--pick", "p90"]) == 2
    assert main(["robust", ipath, good, "--report", str(tmp_path / "r.txt")]) == 2


def test_plot_robust_overlays_plans():
    samples = {"a": [3000.0, 3100.0, 3300.0], "b": [2900.0, 3500.0]}
    ax = plot_robust(samples, {"a": 2950.0, "b": 2800.0})
    gids = {line.get_gid() for line in ax.lines}
    assert {"cdf:a", "cdf:b", "p90:a", "nominal:a", "nominal:b"} <= gids
    ax2 = plot_robust(samples, kind="hist")
    assert {p.get_gid() for p in ax2.patches} >= {"hist:a", "hist:b"}
