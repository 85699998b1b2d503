"""The shared pieces of the planner benchmarks, and ``dp3 bench solve`` end to end on the smallest bench."""
from __future__ import annotations

import csv

from dp3_cp.bench import tables
from dp3_cp.cli.main import main


def _boom(x: int) -> dict:
    raise ValueError(f"bad {x}")


def test_run_isolated_turns_an_exception_into_a_row():
    row = tables.run_isolated(_boom, (3,), {"bench": "b"})
    assert row == {"bench": "b", "status": "error: bad 3"}


def test_markdown_and_csv(tmp_path):
    rows = [{"a": 1.25, "b": None}, {"a": "x", "b": 2}]
    assert tables.markdown(rows, ("a", "b")) == "| a | b |\n|---|---|\n| 1.2 | - |\n| x | 2 |\n"
    tables.write_csv(rows, ("a", "b"), tmp_path / "t.csv")
    assert list(csv.reader((tmp_path / "t.csv").open())) == [["a", "b"], ["1.25", ""], ["x", "2"]]
    assert tables.resolve("bench76").endswith("instances/bench76.json")


def test_bench_solve_writes_a_table_with_a_verified_plan(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["bench", "solve", "tiny1", "--time-limit", "8", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "solve.csv").open()))
    assert [r["bench"] for r in rows] == ["tiny1"]
    assert rows[0]["status"] in ("FEASIBLE", "OPTIMAL") and float(rows[0]["ttc_s"]) >= float(rows[0]["bound_s"])
    assert "| tiny1 | 1 | 1 |" in (out / "solve.md").read_text()
    assert main(["bench", "solve", "tiny1", "--out", str(out)]) == 5  # never over existing tables
