"""``dp3 bench delays``: the paper's delay experiments from the command line (lanes bench)."""
from __future__ import annotations

from dp3_cp.cli.main import main
from dp3_cp.instance import save_instance
from dp3_cp.plan import save_plan


def test_bench_delays_prints_the_table_and_draws_the_plot(tmp_path, lanes, capsys):
    inst, plan, _, _ = lanes
    ipath, ppath = tmp_path / "inst.json", tmp_path / "plan.json"
    save_instance(inst, ipath)
    save_plan(plan, ppath)
    png, csv = tmp_path / "d.png", tmp_path / "d.csv"
    code = main(["bench", "delays", str(ipath), str(ppath), "--delay", "300", "--plot", str(png), "--csv", str(csv)])
    out = capsys.readouterr().out
    assert code == 0, out
    rows = [line for line in out.splitlines() if line.startswith("| ")][1:]
    by = {r.split(" | ")[0].lstrip("| "): r for r in rows}
    assert set(by) == {"no delay", "rig 1, first row (reaches no other rig) (A2)", "B, first hole (B1)"}
    # B finishes last and shares nothing with A: its delay adds exactly to the TTC and its own park arrival
    b = [c.strip() for c in by["B, first hole (B1)"].strip("| ").split("|")]
    assert b[2] == "300.0" and b[3] == "300.0" and b[4] == "0.0" and b[5] == "300.0" and b[6] == "yes"
    assert b[7] == "B +300.0" and b[8] == "yes"   # only B's park arrival moved; within the bound
    a = [c.strip() for c in by["rig 1, first row (reaches no other rig) (A2)"].strip("| ").split("|")]
    assert a[7] == f"A {float(a[4]):+.1f}" and a[8] == "yes"
    assert "none" in by["no delay"]
    assert png.stat().st_size > 0 and csv.read_text().count("\n") == 4
    # the outputs exist now: the same command refuses to overwrite them
    assert main(["bench", "delays", str(ipath), str(ppath), "--plot", str(png)]) == 5
    assert main(["bench", "delays", str(ipath), str(ppath), "--delay", "0"]) == 2
