"""The backtracking search of Mansouri et al. 2016, Figure 7, over pluggable sub-problems.

Each sub-problem collects its decision variables from the common
representation, orders them (``h_var``), proposes values best first
(``h_val``), and validates a value with its own solver while applying it
(``Update`` + ``Solve-p`` of the figure; a rejected value leaves the state as
it was). The engine chooses the sub-problem by ``h_prob`` (the order of the
list it is given: the first sub-problem that has variables), recurses by
pushing a frame, and on a variable with no value left backtracks to the
previous frame and tries its next value. It is written as a loop with an
explicit stack rather than recursion: a bench has a few hundred decisions in
depth.

Statistics: nodes (values accepted), rejections (values refused by a solver),
backtracks, and wall time per sub-problem (s).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Protocol, Sequence


class SubProblem(Protocol):
    """One sub-problem of the meta-CSP."""

    name: str

    def variables(self, state: Any) -> list:
        """The decision variables of this sub-problem in the current state (empty: nothing to decide)."""

    def choose(self, state: Any, variables: list) -> Any:
        """h_var: the variable to branch on."""

    def values(self, state: Any, var: Any) -> Iterator:
        """h_val: the values of ``var``, best first (may be lazy)."""

    def apply(self, state: Any, var: Any, value: Any) -> Any | None:
        """Update the state with ``value`` and validate it; an undo token, or None (state unchanged)."""

    def undo(self, state: Any, token: Any) -> None:
        """Take a value applied by :meth:`apply` out again."""


@dataclass
class SearchStats:
    """Counters of one search; times in seconds."""

    nodes: int = 0
    rejections: int = 0
    backtracks: int = 0
    backjumps: int = 0
    max_depth: int = 0
    time_s: dict[str, float] = field(default_factory=dict)
    #: (sub-problem, description) -> times its variable had no value left (a dead end)
    dead_ends: dict[tuple[str, str], int] = field(default_factory=dict)
    last_dead_end: tuple[str, str] | None = None
    current: str = ""  #: the sub-problem whose variable is being decided
    nodes_by: dict[str, int] = field(default_factory=dict)
    rejections_by: dict[str, int] = field(default_factory=dict)
    backtracks_by: dict[str, int] = field(default_factory=dict)

    def add_time(self, name: str, dt: float) -> None:
        self.time_s[name] = self.time_s.get(name, 0.0) + dt

    def as_dict(self) -> dict:
        return {"nodes": self.nodes, "rejections": self.rejections, "backtracks": self.backtracks,
                "backjumps": self.backjumps, "max_depth": self.max_depth, "time_s": {k: round(v, 3) for k, v in self.time_s.items()},
                "nodes_by": dict(self.nodes_by), "rejections_by": dict(self.rejections_by),
                "backtracks_by": dict(self.backtracks_by),
                "dead_ends": {f"{p}: {d}": n for (p, d), n in
                              sorted(self.dead_ends.items(), key=lambda kv: -kv[1])[:5]}}

    def dead_end(self, problem: "SubProblem", state: Any, var: Any) -> None:
        """Count a variable with no value left, described by the sub-problem's ``describe``."""
        describe = getattr(problem, "describe", None)
        what = describe(state, var) if describe is not None else repr(var)
        key = (problem.name, what)
        self.dead_ends[key] = self.dead_ends.get(key, 0) + 1
        self.last_dead_end = key

    def stuck(self) -> list[str]:
        """Where the search was stuck, for a diagnosis: the dead end met most often and the latest."""
        if not self.dead_ends:
            return []
        by: dict[str, list[tuple[int, str]]] = {}
        for (p, what), n in self.dead_ends.items():
            by.setdefault(p, []).append((n, what))
        # sequencing dead ends follow from the others (no hole can follow one the motion left
        # without a way out): the other sub-problems are named first, up to three dead ends each
        names = sorted(by, key=lambda p: (p == "sequencing", -max(by[p])[0], p))
        out = [f"stuck in {p}: {what} ({n} dead end{'s' if n != 1 else ''})"
               for p in names for n, what in sorted(by[p], key=lambda nw: (-nw[0], nw[1]))[:3]]
        if self.last_dead_end is not None and not any(self.last_dead_end[1] in line for line in out):
            out.append(f"last dead end in {self.last_dead_end[0]}: {self.last_dead_end[1]}")
        return out


@dataclass
class _Frame:
    problem: SubProblem
    var: Any
    values: Iterator
    token: Any = None


class Timeout(Exception):
    """The search ran out of time."""


class Stalled(Timeout):
    """For ``stall_s`` seconds the search went no deeper than its deepest partial assignment and stood
    in no state its caller counts as advanced (see :func:`backtrack`)."""


class Backjump(Exception):
    """Raised by a sub-problem's ``values`` when the variable can have no value whatever the
    decisions of the sub-problems in ``skip`` were: the engine undoes those decisions at once
    and resumes at the latest decision of another sub-problem (a backjump)."""

    def __init__(self, skip: frozenset[str] | set[str], reason: str = ""):
        super().__init__(reason)
        self.skip = frozenset(skip)


def backtrack(state: Any, problems: Sequence[SubProblem], deadline: float,
              stats: SearchStats | None = None, progress: Callable[[SearchStats], None] | None = None,
              progress_every_s: float = 5.0, stall_s: float | None = None,
              advanced: Callable[[Any], bool] | None = None) -> bool:
    """Run the search; True when no variable is left (a solution), False when the space is exhausted.

    Raises :class:`Timeout` when ``time.monotonic()`` passes ``deadline``, and :class:`Stalled`
    when ``stall_s`` seconds passed since the search last went deeper than ever before or stood in a
    state where ``advanced(state)`` holds (the solve's: every hole sequenced); the state is then
    left as it was at that moment (a partial assignment). ``progress`` is called with the
    statistics at most every ``progress_every_s`` seconds.
    """
    stats = stats if stats is not None else SearchStats()
    stack: list[_Frame] = []
    last_report = deeper_at = time.monotonic()

    def timed(name: str, fn, *args):
        t0 = time.monotonic()
        try:
            return fn(*args)
        finally:
            stats.add_time(name, time.monotonic() - t0)

    def try_values(frame: _Frame) -> bool:
        p = frame.problem
        stats.current = p.name
        while True:
            if time.monotonic() > deadline:
                raise Timeout()
            value = timed(p.name, next, frame.values, None)
            if value is None:
                stats.dead_end(frame.problem, state, frame.var)
                return False
            token = timed(p.name, p.apply, state, frame.var, value)
            if token is not None:
                frame.token = token
                stats.nodes += 1
                stats.nodes_by[p.name] = stats.nodes_by.get(p.name, 0) + 1
                return True
            stats.rejections += 1
            stats.rejections_by[p.name] = stats.rejections_by.get(p.name, 0) + 1

    while True:
        now = time.monotonic()
        if now > deadline:
            raise Timeout()
        if stall_s is not None:
            if advanced is not None and advanced(state):
                deeper_at = now
            elif now - deeper_at > stall_s:
                raise Stalled()
        if progress is not None and now - last_report >= progress_every_s:
            progress(stats)
            last_report = now
        chosen = None
        for p in problems:  # h_prob: the first sub-problem with decision variables
            vars_ = timed(p.name, p.variables, state)
            if vars_:
                chosen = (p, timed(p.name, p.choose, state, vars_))
                break
        if chosen is None:
            return True
        p, var = chosen
        frame = _Frame(p, var, iter(timed(p.name, p.values, state, var)))
        skip: frozenset[str] = frozenset()
        while True:
            try:
                if not skip and try_values(frame):
                    break
            except Backjump as jump:
                skip = jump.skip
                stats.backjumps += 1
                stats.dead_end(frame.problem, state, frame.var)
            if not stack:
                return False
            frame = stack.pop()
            timed(frame.problem.name, frame.problem.undo, state, frame.token)
            frame.token = None
            stats.backtracks += 1
            name = frame.problem.name
            stats.backtracks_by[name] = stats.backtracks_by.get(name, 0) + 1
            if name not in skip:
                skip = frozenset()
        stack.append(frame)
        if len(stack) > stats.max_depth:
            stats.max_depth, deeper_at = len(stack), time.monotonic()
