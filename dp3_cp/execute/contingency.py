"""Contingencies injected into a simulated run, and their command-line syntax.

* :class:`Delay` ``RIG:HOLE:KIND:SECONDS``: one activity of ``RIG`` lasts
  ``SECONDS`` longer than drawn. ``KIND`` is ``level``, ``drill``, ``delevel``
  on hole ``HOLE``, or ``move`` for the move that arrives at ``HOLE`` (``park``
  for the move to the park pose); a delayed move is driven more slowly over
  its whole length, so no speed limit is broken.
* :class:`Stop` ``RIG:T:SECONDS``: an unplanned stop; from time ``T`` (s) the rig
  halts for ``SECONDS`` (a move halts at its next path sample, an activity is
  paused, a rig already waiting cannot leave before ``T + SECONDS``).
* :class:`Breakdown` ``RIG:T``: the rig leaves the bench at time ``T`` (s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

from ..errors import InputError, Problem
from ..instance import Instance
from ..plan import PARK

DELAY_KINDS = ("move", "level", "drill", "delevel")


@dataclass(frozen=True)
class Delay:
    """``seconds`` more for activity ``kind`` of ``rig`` at ``hole`` (for ``move``: the move to ``hole``)."""

    rig: str
    hole: str
    kind: str
    seconds: float

    def to_json(self) -> dict:
        return {"type": "delay", "rig": self.rig, "hole": self.hole, "kind": self.kind, "seconds": self.seconds}

    def __str__(self) -> str:
        return f"{self.rig}:{self.hole}:{self.kind}:{self.seconds:g}"


@dataclass(frozen=True)
class Stop:
    """An unplanned stop of ``rig`` from ``t`` (s) for ``seconds``."""

    rig: str
    t: float
    seconds: float

    def to_json(self) -> dict:
        return {"type": "stop", "rig": self.rig, "t": self.t, "seconds": self.seconds}

    def __str__(self) -> str:
        return f"{self.rig}:{self.t:g}:{self.seconds:g}"


@dataclass(frozen=True)
class Breakdown:
    """``rig`` leaves the bench at ``t`` (s)."""

    rig: str
    t: float

    def to_json(self) -> dict:
        return {"type": "breakdown", "rig": self.rig, "t": self.t}

    def __str__(self) -> str:
        return f"{self.rig}:{self.t:g}"


Contingency = Delay | Stop | Breakdown


def _number(text: str, what: str, option: str, raw: str, *, positive: bool = False) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(Problem(option, raw, f"{what}: expected a number, got {text!r}")) from None
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise InputError(Problem(option, raw, f"{what}: expected a {'positive' if positive else 'non-negative'} "
                                              f"number, got {text!r}"))
    return v


def _rig(text: str, instance: Instance | None, option: str, raw: str) -> str:
    if instance is not None and text not in {r.id for r in instance.rigs}:
        ids = ", ".join(r.id for r in instance.rigs)
        raise InputError(Problem(option, raw, f"unknown rig {text!r} (rigs: {ids})"))
    return text


def parse_delay(raw: str, instance: Instance | None = None) -> Delay:
    """``RIG:HOLE:KIND:SECONDS`` -> :class:`Delay` (raises InputError naming what is wrong)."""
    parts = raw.split(":")
    if len(parts) != 4:
        raise InputError(Problem("--delay", raw, "expected RIG:HOLE:KIND:SECONDS"))
    rig, hole, kind, secs = parts
    rig = _rig(rig, instance, "--delay", raw)
    if kind not in DELAY_KINDS:
        raise InputError(Problem("--delay", raw, f"KIND: expected one of {', '.join(DELAY_KINDS)}, got {kind!r}"))
    if instance is not None:
        ok = {t.id for t in instance.targets} | ({PARK} if kind == "move" else set())
        if hole not in ok:
            raise InputError(Problem("--delay", raw, f"HOLE: unknown target {hole!r}"))
    return Delay(rig, hole, kind, _number(secs, "SECONDS", "--delay", raw))


def parse_stop(raw: str, instance: Instance | None = None) -> Stop:
    """``RIG:T:SECONDS`` -> :class:`Stop`."""
    parts = raw.split(":")
    if len(parts) != 3:
        raise InputError(Problem("--stop", raw, "expected RIG:T:SECONDS"))
    rig = _rig(parts[0], instance, "--stop", raw)
    return Stop(rig, _number(parts[1], "T", "--stop", raw), _number(parts[2], "SECONDS", "--stop", raw))


def parse_breakdown(raw: str, instance: Instance | None = None) -> Breakdown:
    """``RIG:T`` -> :class:`Breakdown`."""
    parts = raw.split(":")
    if len(parts) != 2:
        raise InputError(Problem("--breakdown", raw, "expected RIG:T"))
    rig = _rig(parts[0], instance, "--breakdown", raw)
    return Breakdown(rig, _number(parts[1], "T", "--breakdown", raw))


def parse_all(delays: Iterable[str] = (), stops: Iterable[str] = (), breakdowns: Iterable[str] = (),
              instance: Instance | None = None) -> list[Contingency]:
    """Every contingency of the command line, checked against the instance's rigs and targets."""
    out: list[Contingency] = [parse_delay(d, instance) for d in delays]
    out += [parse_stop(s, instance) for s in stops]
    out += [parse_breakdown(b, instance) for b in breakdowns]
    seen = set()
    for c in out:
        if isinstance(c, Breakdown):
            if c.rig in seen:
                raise InputError(Problem("--breakdown", str(c), f"rig {c.rig!r} breaks down more than once"))
            seen.add(c.rig)
    return out


def from_json(doc: dict) -> Contingency:
    """The inverse of ``to_json`` (used by the event log)."""
    kind = doc["type"]
    if kind == "delay":
        return Delay(doc["rig"], doc["hole"], doc["kind"], float(doc["seconds"]))
    if kind == "stop":
        return Stop(doc["rig"], float(doc["t"]), float(doc["seconds"]))
    return Breakdown(doc["rig"], float(doc["t"]))
