"""The :class:`Violation` record and the collector that caps repeats.

A violation names the rule (a short id such as ``"speed"``), the rig, the leg
index, the time (s) and a message with the measured value against the limit.
Repeats of one rule on one leg are folded into the first one with a count, so
that a badly broken plan still reads in a screenful.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Hashable

#: rule ids in the order of docs/RULES.md (used to sort violations)
RULE_IDS: tuple[str, ...] = (
    "instance", "rigs", "drill-once", "leg-order", "time", "duration", "ttc",
    "continuity", "heading", "spacing", "gear", "curvature", "sideways", "speed", "gear-change",
    "reverse-out", "geofence", "obstacle", "pile", "rig-overlap", "drill-last", "forbid", "removed",
)


@dataclass(frozen=True)
class Violation:
    """One broken rule: rule id, rig id, leg index, time (s), message; ``repeats`` more like it on that leg."""

    rule: str
    rig: str | None
    leg: int | None
    time: float | None
    message: str
    repeats: int = 0

    def __str__(self) -> str:
        where = []
        if self.rig is not None:
            where.append(f"rig {self.rig}")
        if self.leg is not None:
            where.append(f"leg {self.leg}")
        if self.time is not None:
            where.append(f"t={self.time:.3f} s")
        text = f"{self.rule}: " + (" ".join(where) + ": " if where else "") + self.message
        if self.repeats:
            text += f" (and {self.repeats} more on this leg)"
        return text


class Collector:
    """Gathers violations; the same rule on the same rig, leg and ``key`` is kept once with a count."""

    def __init__(self) -> None:
        self._first: dict[Hashable, Violation] = {}
        self._more: dict[Hashable, int] = {}

    def add(self, rule: str, rig: str | None, leg: int | None, time: float | None, message: str,
            *, key: Hashable = None, count: int = 1) -> None:
        """Record ``count`` instances of a violation; only the first one's message is kept."""
        assert rule in RULE_IDS, rule
        k = (rule, rig, leg, key)
        if k in self._first:
            self._more[k] += count
        else:
            self._first[k] = Violation(rule, rig, leg, None if time is None else float(time), message)
            self._more[k] = count - 1

    def violations(self) -> list[Violation]:
        """The violations in the order they were first found."""
        return [replace(v, repeats=self._more[k]) if self._more[k] else v for k, v in self._first.items()]
