"""Progress displays: the compact text form off a terminal, the live form on one, and their CLI wiring."""
from __future__ import annotations

import io
import math
import os
import select
import subprocess
import sys

import pytest

from dp3_cp.cli import solve as cli_solve
from dp3_cp.cli.main import main
from dp3_cp.progress import RunStatus, SolveStatus, Steps, TableBar, clock, hmin, is_terminal


class FakeClock:
    """A wall clock the test moves by hand (s)."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def fake_solve_events(clock: FakeClock, status: SolveStatus) -> None:
    """What solve_cp emits (the lead's contract): table counts, then a search event about once a second."""
    for done in range(0, 1001, 50):
        status({"stage": "tables", "done": done, "total": 1000})
        clock.t += 1.0
    ttc = None
    for s in range(1, 41):
        clock.t += 1.0
        if s == 5:
            ttc = 20000.0
        if s == 30:
            ttc = 19494.0
        status({"stage": "search", "elapsed_s": float(s), "ttc_s": ttc,
                "bound_s": 18860.1 if s >= 3 else None, "improved_at_s": None if ttc is None else
                (5.0 if s < 30 else 30.0)})
    status.close()


def test_formats() -> None:
    assert hmin(19494.0) == "5:25" and hmin(59.0) == "0:01" and hmin(None) == "-"
    assert clock(42.4) == "42 s" and clock(185) == "3 min 05 s" and clock(3720) == "1 h 02 min"
    assert not is_terminal(io.StringIO())


def test_solve_status_compact_form() -> None:
    clk, out = FakeClock(), io.StringIO()
    status = SolveStatus(time_limit_s=60.0, stream=out, every_s=10.0, now=clk)
    fake_solve_events(clk, status)
    lines = out.getvalue().splitlines()
    table = [ln for ln in lines if ln.startswith("motion tables")]
    # a line when the build starts, one every 10 s of it (20 s in all), one when it ends: no flood
    assert table[0] == "motion tables: 0/1000 (0 %)"
    assert any("/s, about" in ln and "left)" in ln for ln in table[1:-1])
    assert table[-1] == "motion tables: 1000 built in 20 s"
    assert len(table) <= 4
    search = [ln for ln in lines if ln.startswith("searching")]
    # each improvement has its line, at once
    assert any("best TTC 5:33 h:min (20000 s)" in ln and "last improved at 5 s" in ln for ln in search)
    improved = [ln for ln in search if "best TTC 5:25 h:min (19494 s)" in ln]
    assert improved and improved[0].startswith("searching 30 s of 1 min 00 s")
    # it ends on the final state, with the gap
    assert search[-1].startswith("searching 40 s of 1 min 00 s")
    assert "lower bound 5:14 h:min" in search[-1] and "gap 3.3 %" in search[-1]
    # 40 events, but about one line per 10 s plus the improvements
    assert len(search) <= 8
    assert "\r" not in out.getvalue()


def test_solve_status_live_form_redraws_one_line() -> None:
    clk, out = FakeClock(), io.StringIO()
    status = SolveStatus(time_limit_s=60.0, stream=out, live=True, now=clk)
    fake_solve_events(clk, status)
    text = out.getvalue()
    assert "\r" in text  # tqdm redraws in place
    assert "motion tables: 1000 built in 20 s" in text
    assert "best TTC 5:25 h:min (19494 s)" in text.rsplit("\r", 1)[-1] or "best TTC 5:25" in text
    status.write("a log line")
    assert "a log line" in out.getvalue()


def test_table_bar_repeated_end_and_a_second_build() -> None:
    clk, out = FakeClock(), io.StringIO()
    bar = TableBar(stream=out, now=clk)
    bar(10, 10)
    bar(10, 10)  # the oracle and solve_cp both reporting the same count
    assert out.getvalue().count("built in") == 1
    bar(0, 5)  # the tables of a re-planning
    clk.t += 3
    bar(5, 5)
    assert out.getvalue().splitlines()[-1] == "motion tables: 5 built in 3 s"


def test_table_bar_of_a_table_cut_short_says_what_it_left() -> None:
    """The oracle ends a cut table at done < total; the next table (a rig's legs) and the search follow."""
    clk, out = FakeClock(), io.StringIO()
    bar = TableBar(stream=out, now=clk)
    bar(0, 1000)
    clk.t += 30
    bar(400, 1000)  # the end of the cut hole part (and the first rig's legs)
    bar(0, 129)  # the second rig's legs
    clk.t += 2
    bar(129, 129)
    assert out.getvalue().splitlines()[-1] == "motion tables: 529 built in 32 s (600 left unanswered at the " \
        "time limit's share)"


def test_run_status_and_steps_compact() -> None:
    clk, out = FakeClock(), io.StringIO()
    run = RunStatus(planned_ttc_s=7200.0, stream=out, every_s=5.0, now=clk)
    for t in range(1, 7201):
        if t % 100 == 0:
            clk.t += 1.0  # 100 ticks a second of wall time
        run(float(t), 7200.0 + t / 10)
    run.close()
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("simulated 0:00 h:min of TTC estimate 2:00 h:min, 0 %")
    assert 10 <= len(lines) <= 16  # one line per 5 s of wall time, not one per tick
    assert lines[-1].startswith("simulated 1:5") and "(planned 2:00, +" in lines[-1]
    live, clk2 = io.StringIO(), FakeClock()
    run = RunStatus(planned_ttc_s=7200.0, stream=live, live=True, now=clk2)
    for t in range(1, 1001):
        clk2.t += 0.01
        run(float(t), 7200.0)
    run.close()
    assert 45 <= live.getvalue().count("\rsimulated 0:") <= 55  # redrawn in place, every 0.2 s of the 10 s
    out2 = io.StringIO()
    steps = Steps(3, stream=out2)
    for name in ("a", "b", "c"):
        steps.advance(name)
    steps.close()
    assert out2.getvalue().splitlines() == ["benches 1/3 done (a)", "benches 2/3 done (b)", "benches 3/3 done (c)"]


def test_cli_solve_passes_progress_when_the_solver_takes_it(monkeypatch, capsys, instances_dir) -> None:
    """dp3 solve hands its status to a solver that accepts ``progress`` and prints its compact form off a terminal."""
    real = cli_solve.SOLVERS["cp"]
    seen = {}

    def solver(instance, *, progress=None, **kw):
        seen["progress"] = progress
        progress({"stage": "tables", "done": 0, "total": 4})
        progress({"stage": "tables", "done": 4, "total": 4})
        res = real(instance, **kw)
        progress({"stage": "search", "elapsed_s": 1.0, "ttc_s": res.ttc_s, "bound_s": res.lower_bound_s,
                  "improved_at_s": 1.0})
        return res

    monkeypatch.setitem(cli_solve.SOLVERS, "cp", solver)
    assert main(["solve", str(instances_dir / "tiny1.json"), "--time-limit", "30", "--first"]) == 0
    cap = capsys.readouterr()
    assert isinstance(seen["progress"], SolveStatus)
    assert "motion tables: 4 built in" in cap.err
    assert "searching 1 s of 30 s | best TTC" in cap.err
    assert "status      " in cap.out and "searching" not in cap.out  # the summary on stdout, progress on stderr


def test_cli_solve_without_the_hook_and_quiet(monkeypatch, capsys, instances_dir) -> None:
    real = cli_solve.SOLVERS["cp"]
    monkeypatch.setitem(cli_solve.SOLVERS, "cp", lambda instance, **kw: real(instance, **kw))
    assert not cli_solve.accepts(cli_solve.SOLVERS["cp"], "progress")
    assert main(["solve", str(instances_dir / "tiny1.json"), "--time-limit", "30", "--first"]) == 0
    assert capsys.readouterr().err.startswith("solving tiny1 (1 hole, 1 rig) for at most 30 s")
    assert main(["solve", str(instances_dir / "tiny1.json"), "--time-limit", "30", "--first", "-q"]) == 0
    cap = capsys.readouterr()
    assert cap.err == "" and "status      " in cap.out


@pytest.mark.slow
def test_simulate_progress_through_a_pipe(tmp_path, instances_dir) -> None:
    """``dp3 simulate`` with stdout and stderr pipes: compact lines, no carriage returns."""
    from dp3_cp import load_instance, save_plan, solve_cp, verify

    inst = load_instance(instances_dir / "tiny1.json")
    res = solve_cp(inst, time_limit=30, target_ttc_s=math.inf)  # the first verified plan
    assert res.plan is not None and verify(inst, res.plan) == []
    plan = tmp_path / "p.json"
    save_plan(res.plan, plan)
    env = dict(os.environ, PYTHONPATH=str(instances_dir.parent))
    run = [sys.executable, "-m", "dp3_cp"]
    got = subprocess.run(run + ["simulate", str(instances_dir / "tiny1.json"), str(plan), "-o",
                                str(tmp_path / "ex.json")], capture_output=True, text=True, env=env, timeout=300)
    assert got.returncode == 0, got.stderr
    assert "\r" not in got.stderr
    assert got.stderr.splitlines()[0].startswith("simulated 0:00 h:min of TTC estimate")
    assert "executed plan verified" in got.stdout


def test_bench_solve_shows_benches_done(tmp_path, capsys, instances_dir) -> None:
    """``dp3 bench solve``: a row per bench on stdout, benches done / total on stderr (off a terminal: lines)."""
    assert main(["bench", "solve", str(instances_dir / "tiny1.json"), "--time-limit", "6",
                 "--out", str(tmp_path)]) == 0
    cap = capsys.readouterr()
    assert "benches 1/1 done (tiny1: " in cap.err
    assert cap.out.startswith("bench=tiny1 | ")
    assert (tmp_path / "solve.md").exists()


def test_live_display_on_a_pseudo_terminal_without_a_size() -> None:
    """On a terminal that reports no size (a pty of CI or ``script``), the live line is still drawn."""
    pty = pytest.importorskip("pty")
    master, slave = pty.openpty()
    try:
        stream = os.fdopen(slave, "w", encoding="utf-8", closefd=False)
        run = RunStatus(planned_ttc_s=600.0, stream=stream)
        assert run.live
        run(60.0, 600.0)
        run.close()
        stream.close()
        got = b""
        while select.select([master], [], [], 0.5)[0]:
            got += os.read(master, 4096)
        assert "simulated 0:01 h:min of TTC estimate 0:10 h:min, 10 % (planned 0:10, +0 s)" in got.decode()
    finally:
        os.close(slave)
        os.close(master)


def test_solve_closes_the_table_bar_when_the_search_starts(monkeypatch, instances_dir) -> None:
    """With the tables cut short (done < total at their end), solve_cp's first search event comes as soon
    as they are, so the display prints its table line then (not at the first plan, with a later time)."""
    import dp3_cp.cp.solve as cp_solve
    from dp3_cp.instance import load_instance
    from dp3_cp.verify import verify
    monkeypatch.setattr(cp_solve, "TABLE_SHARE", 1e-9)  # the hole part is cut before it starts
    events, out = [], io.StringIO()
    status = SolveStatus(time_limit_s=5.0, stream=out)

    def progress(event: dict) -> None:
        events.append(dict(event))
        status(event)
    inst = load_instance(instances_dir / "tiny8.json")
    res = cp_solve.solve_cp(inst, time_limit=5.0, workers=1, progress=progress, target_ttc_s=math.inf)
    status.close()
    if res.plan is not None:
        assert verify(inst, res.plan) == []
    assert res.stats["tables_unanswered"] > 0
    first = next(k for k, e in enumerate(events) if e["stage"] == "search")
    assert all(e["stage"] == "tables" for e in events[:first]) and first > 0
    assert events[first]["ttc_s"] is None and events[first]["elapsed_s"] < 5.0
    lines = out.getvalue().splitlines()
    table = next(k for k, ln in enumerate(lines) if " built in " in ln)
    assert "left unanswered at the time limit's share" in lines[table]
    assert not any(ln.startswith("searching") for ln in lines[:table])
