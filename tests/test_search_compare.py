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


def test_cli_solve_search_backward(instances_dir, tmp_path):
    out = tmp_path / "plan.json"
    assert main(["solve", str(instances_dir / "tiny1.json"), "--solver", "search", "--direction", "backward",
                 "--time-limit", "60", "-q", "-o", str(out)]) == 0
    plan = load_plan(out)
    assert plan.solver["direction"] == "backward"
    assert verify(load_instance(instances_dir / "tiny1.json"), plan) == []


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


def test_corpus_table_plot_and_table1(tmp_path):
    """The --corpus pieces without solving: the bench list with index.json, the table with its
    summary and the paper's Table 1, the TTC ratio plot."""
    import json

    import matplotlib
    matplotlib.use("Agg")

    from dp3_cp.bench.compare import CORPUS_COLUMNS, corpus_benches, corpus_markdown
    from dp3_cp.plotting.compare import plot_ttc_ratio

    for name in ("a", "b"):
        (tmp_path / f"{name}.json").write_text("{}")
    (tmp_path / "index.json").write_text(json.dumps({"benches": [{"file": "b.json", "expected": "infeasible"}]}))
    assert [(p.name, e) for p, e in corpus_benches(tmp_path)] == [("a.json", ""), ("b.json", "infeasible")]
    rows = [{"bench": "a", "holes": 27, "rigs": 2, "expected": "feasible", "search_status": "FEASIBLE",
             "search_first_s": 30.0, "search_ttc_s": 1000.0, "cp_status": "FEASIBLE", "cp_first_s": 5.0,
             "cp_ttc_s": 900.0, "ratio_cp_search": 0.9, "bound_s": 800.0},
            {"bench": "b", "holes": 40, "rigs": 1, "expected": "infeasible", "search_status": "NO_PLAN",
             "cp_status": "NO_PLAN", "search_note": "stuck in allocation: no rig may drill T002 (rules.forbid)"}]
    md = corpus_markdown(rows, 120.0, tmp_path)
    assert "search 1, CP-SAT 1" in md and "median TTC ratio CP-SAT / search 0.900" in md
    assert "| a | 27 | 2 | feasible | FEASIBLE | 30.0 | 1000.0 | FEASIBLE | 5.0 | 900.0 | 0.9 | 800.0 |" in md
    assert "| 27 | 8.68 min | 0.21 min | not run | not run |" in md and "i7-3770M" in md
    assert md.count("\n| ") >= len(rows) + 1 and len(CORPUS_COLUMNS) == 13
    ax = plot_ttc_ratio([{"holes": 27, "cp_ttc_s": 900.0, "search_ttc_s": 1000.0, "bound_s": 800.0},
                         {"holes": 40, "cp_ttc_s": 700.0, "search_ttc_s": None}])
    ratio = next(c for c in ax.collections if c.get_gid() == "ratio")
    assert ratio.get_offsets().tolist() == [[27.0, 0.9]]
    assert any(c.get_gid() == "cp-only" for c in ax.collections)
    png = tmp_path / "r.png"
    ax.figure.savefig(png)
    assert png.stat().st_size > 1000


def test_corpus_compare_fans_the_benches_out_and_verifies_every_plan(instances_dir, tmp_path):
    """dp3 bench compare --corpus --jobs 2: two benches at once on a local Dask cluster, each with both
    solvers (run_solver verifies every plan: a plan that breaks a rule is a status, not a TTC), one
    table row per bench in name order, the CP-SAT threads reaching the task (a shared value named
    ``workers`` once went to Client.submit instead)."""
    import shutil

    folder = tmp_path / "corpus"
    folder.mkdir()
    for name in ("tiny2_row", "tiny1"):
        shutil.copy(instances_dir / f"{name}.json", folder / f"{name}.json")
    out = tmp_path / "out"
    assert main(["bench", "compare", "--corpus", str(folder), "--time-limit", "8", "--jobs", "2", "--workers", "1",
                 "--out", str(out)]) == 0
    with open(out / "compare_corpus.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["bench"] for r in rows] == ["tiny1", "tiny2_row"]
    for r in rows:
        assert r["search_status"] == "FEASIBLE" and r["cp_status"] == "FEASIBLE", r
        assert float(r["bound_s"]) <= min(float(r["search_ttc_s"]), float(r["cp_ttc_s"])) + 1e-6
    assert [r["holes"] for r in rows] == ["1", "2"]
    assert "2 benches at a time" in (out / "compare_corpus.md").read_text()
