"""Records of a run: the append-only event log (JSON lines) and the TTC history (CSV).

Event log, ``dp3-events/1``: the first line is a header naming the instance,
the plan (SHA-256 of its JSON) and the run's settings (seed, noise,
contingencies, re-planning); then one line per tick,
``{"t": tick start (s), "events": [...], "ttc": estimate (s)}``, written and
flushed when the tick is over. A run killed mid-write leaves at most one partial
last line, which :func:`read_log` drops; resuming applies the complete ticks
again and appends the rest.
"""
from __future__ import annotations

import csv
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from ..errors import InputError, Problem
from ..plan import Plan

LOG_FORMAT = "dp3-events/1"


def plan_digest(plan: Plan) -> str:
    """SHA-256 (hex) of a plan's canonical JSON."""
    return hashlib.sha256(json.dumps(plan.to_json(), sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def make_header(plan: Plan, settings: dict[str, Any]) -> dict:
    return {"format": LOG_FORMAT, "instance": plan.instance, "plan_sha256": plan_digest(plan),
            "settings": settings}


@dataclass
class LogContent:
    header: dict
    ticks: list[dict]
    valid_bytes: int  #: length of the file's complete lines (where appending resumes)


def read_log(path: str | Path) -> LogContent:
    """The header and complete tick lines of an event log (a partial last line is dropped)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(Problem(str(path), "", f"cannot read the event log: {exc}")) from None
    lines = data.split(b"\n")
    complete = lines[:-1]  # the part after the last newline is partial (or empty)
    if not complete:
        raise InputError(Problem(str(path), "", "empty event log: no header line"))
    try:
        header = json.loads(complete[0])
    except json.JSONDecodeError:
        raise InputError(Problem(str(path), "line 1", "not a JSON header line")) from None
    if not isinstance(header, dict) or header.get("format") != LOG_FORMAT:
        raise InputError(Problem(str(path), "line 1", f"expected a {LOG_FORMAT} header"))
    ticks = []
    size = len(complete[0]) + 1
    for k, line in enumerate(complete[1:], start=2):
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            break  # a torn line: everything from here on is dropped
        if not isinstance(rec, dict) or "t" not in rec or "events" not in rec:
            raise InputError(Problem(str(path), f"line {k}", "expected a tick record {t, events, ttc}"))
        ticks.append(rec)
        size += len(line) + 1
    return LogContent(header, ticks, size)


class EventLog:
    """Appends tick records to an event log, flushing each line."""

    def __init__(self, fh: IO[str]):
        self.fh = fh

    @classmethod
    def create(cls, path: str | Path, header: dict) -> "EventLog":
        fh = open(path, "w", encoding="utf-8")
        log = cls(fh)
        log.write(header)
        return log

    @classmethod
    def append_to(cls, path: str | Path, valid_bytes: int) -> "EventLog":
        fh = open(path, "r+", encoding="utf-8")
        fh.truncate(valid_bytes)
        fh.seek(valid_bytes)
        return cls(fh)

    def write(self, rec: dict) -> None:
        self.fh.write(json.dumps(rec, separators=(",", ":")) + "\n")
        self.fh.flush()

    def close(self) -> None:
        self.fh.close()


def write_ttc_csv(history: list[tuple[float, float]], path: str | Path) -> None:
    """The TTC history as CSV: ``t_s,ttc_s`` per tick."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "ttc_s"])
        for t, ttc in history:
            w.writerow([f"{t:.0f}", f"{ttc:.3f}"])


def read_ttc_csv(path: str | Path) -> list[tuple[float, float]]:
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return [(float(a), float(b)) for a, b in rows[1:]]
