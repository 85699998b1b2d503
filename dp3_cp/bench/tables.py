"""What the planner benchmarks share: bench names, a run in a fresh process, tables, the machine line."""
from __future__ import annotations

import csv
import io
import multiprocessing as mp
import os
import platform
from pathlib import Path
from typing import Any, Callable, Sequence

INSTANCES = Path(__file__).resolve().parent.parent.parent / "instances"  #: the bundled benches


def resolve(name: str) -> str:
    """An instance file: a path as given, else a bundled bench's name (``bench76``)."""
    p = Path(name)
    if p.suffix == ".json" or p.exists():
        return str(p)
    return str(INSTANCES / f"{name}.json")


def _child(fn: Callable[..., dict], args: tuple, error_row: dict, q: Any) -> None:
    try:
        q.put(fn(*args))
    except Exception as exc:  # reported as a row, the table goes on
        q.put({**error_row, "status": f"error: {exc}"})


def run_isolated(fn: Callable[..., dict], args: tuple, error_row: dict) -> dict:
    """``fn(*args)`` (a module-level function returning a table row) in a fresh process, so that
    timings and peak memory are its own; an exception becomes ``error_row`` with its status."""
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(fn, args, error_row, q))
    p.start()
    row = q.get()
    p.join()
    return row


def fmt(v: Any) -> str:
    """A table cell: ``-`` for missing, one decimal for floats."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.1f}"
    return str(v)


def markdown(rows: list[dict], columns: Sequence[str]) -> str:
    """A markdown table of ``rows`` over ``columns``."""
    out = io.StringIO()
    out.write("| " + " | ".join(columns) + " |\n|" + "---|" * len(columns) + "\n")
    for r in rows:
        out.write("| " + " | ".join(fmt(r.get(c)) for c in columns) + " |\n")
    return out.getvalue()


def write_csv(rows: list[dict], columns: Sequence[str], path: Path) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c) for c in columns})


def machine() -> str:
    """A one-line description of this machine (CPU, count, platform, Python)."""
    cpu = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), "")
    except OSError:
        pass
    return f"{cpu or platform.processor() or 'unknown CPU'}, {os.cpu_count()} logical CPUs, " \
           f"{platform.system()} {platform.release()}, Python {platform.python_version()}"
