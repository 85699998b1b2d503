"""dp3 solve --solver search and the compare table/plot writers."""
from __future__ import annotations

import csv

from dp3_cp.bench.compare import COLUMNS, markdown, plot
from dp3_cp.cli.main import main
from dp3_cp.instance import load_instance
from dp3_cp.plan import load_plan
from dp3_cp.verify import verify


def test_cli_solve_search_without_patterns_writes_a_verified_plan(instances_dir, tmp_path, capsys):
    out = tmp_path / "plan.json"
    code = main(["solve", str(instances_dir / "tiny1.json"), "--solver", "search", "--no-patterns",
                 "--time-limit", "60", "-q", "-o", str(out)])
    assert code == 0
    plan = load_plan(out)
    assert plan.solver["name"] == "search" and plan.solver["patterns"] == []
    assert verify(load_instance(instances_dir / "tiny1.json"), plan) == []
    assert "status      FEASIBLE" in capsys.readouterr().out
    # the output is never replaced silently
    assert main(["solve", str(instances_dir / "tiny1.json"), "--solver", "search", "-q", "-o", str(out)]) == 5


def test_compare_table_and_plot(tmp_path):
    rows = [{"bench": "b1", "holes": 3, "rigs": 1, "solver": "search+patterns", "status": "FEASIBLE",
             "first_s": 1.5, "ttc_s": 900.0, "bound_s": None, "gap_pct": None, "wall_s": 1.6},
            {"bench": "b1", "holes": 3, "rigs": 1, "solver": "search", "status": "NO_PLAN", "first_s": None,
             "ttc_s": None, "bound_s": None, "gap_pct": None, "wall_s": 10.0}]
    md = markdown(rows, 10.0, "machine: test")
    lines = md.splitlines()
    assert lines[0].startswith("Time limit 10 s per run; machine: test")
    assert "| b1 | 3 | 1 | search+patterns | FEASIBLE | 1.5 | 900.0 | - | - | 1.6 |" in md
    assert len([ln for ln in lines if ln.startswith("| b1")]) == 2
    png = tmp_path / "c.png"
    plot(rows, 10.0, png)
    assert png.stat().st_size > 1000
    with (tmp_path / "c.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(COLUMNS), extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    assert (tmp_path / "c.csv").read_text().splitlines()[0] == ",".join(COLUMNS)
