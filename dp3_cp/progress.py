"""What a planner sees while a command runs: progress bars and one live status line.

Three displays, each a callable the long-running code reports to:

- :class:`TableBar` - ``progress(done, total)`` while the motion tables are built
  (the hook of :class:`dp3_cp.motion.oracle.Oracle`): done / total, rate, time left.
- :class:`SolveStatus` - the event dicts of ``solve_cp(..., progress=...)``:
  ``{"stage": "tables", "done", "total"}`` while the tables are built, then
  ``{"stage": "search", "elapsed_s", "ttc_s", "bound_s", "improved_at_s"}`` (s, None
  while unknown): one status line with the elapsed time, the best verified TTC in
  h:min, the lower bound, the gap and when the plan last improved.
- :class:`RunStatus` - ``progress(t_s, ttc_s)`` of a simulated run (simulated time
  against the TTC estimate); :class:`Steps` - done / total of a sweep (benches).

On a terminal they draw with tqdm (a live bar or line, redrawn in place). Elsewhere
(CI logs, notebooks, a pipe) they print a compact text form instead: a line at
each improvement and at most one line every ``every_s`` seconds otherwise, so a
log stays short. tqdm is used rather than hand-written carriage returns because
it handles terminal widths, rates and time estimates, and clears its line when
other text is written (:meth:`write`).
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable, TextIO

from tqdm import tqdm


def hmin(seconds: float | None) -> str:
    """``seconds`` as h:min, e.g. 19494 -> "5:25"; "-" for None."""
    if seconds is None:
        return "-"
    m = int(round(seconds / 60.0))
    return f"{m // 60}:{m % 60:02d}"


def clock(seconds: float) -> str:
    """Elapsed wall time for people: "42 s", "3 min 05 s", "1 h 02 min"."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def is_terminal(stream: TextIO) -> bool:
    """True when ``stream`` is an interactive terminal (live display), False for files, pipes, notebooks."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _tqdm(stream: TextIO, **kw: Any) -> tqdm:
    """A tqdm bar on ``stream`` that follows the terminal's size; 80 x 24 when it reports none (a pty
    without a window size, where tqdm would otherwise cut every line to nothing)."""
    try:
        size = os.get_terminal_size(stream.fileno())
    except (AttributeError, ValueError, OSError):
        size = os.terminal_size((0, 0))
    if size.columns > 0 and size.lines > 0:
        kw["dynamic_ncols"] = True
    else:
        kw.update(ncols=80, nrows=24)
    return tqdm(file=stream, **kw)


class _Display:
    """A live tqdm line on a terminal, or compact printed lines elsewhere (see the module docstring)."""

    def __init__(self, stream: TextIO | None = None, live: bool | None = None, every_s: float = 10.0,
                 now: Callable[[], float] = time.monotonic):
        self.stream = stream if stream is not None else sys.stderr
        self.live = is_terminal(self.stream) if live is None else live
        self.every_s = every_s
        self.now = now
        self._bar: tqdm | None = None
        self._printed_at: float | None = None  # wall time of the last compact line

    def _print(self, line: str) -> None:
        print(line, file=self.stream, flush=True)
        self._printed_at = self.now()

    def _due(self) -> bool:
        return self._printed_at is None or self.now() - self._printed_at >= self.every_s

    def write(self, line: str, file: TextIO | None = None) -> None:
        """Print ``line`` (to ``file``, default this display's stream) without garbling a live bar."""
        out = file if file is not None else self.stream
        if self.live:
            tqdm.write(line, file=out)  # clears the live bars, writes, redraws them
        else:
            print(line, file=out, flush=True)

    def _close_bar(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


class TableBar(_Display):
    """``progress(done, total)`` while motion tables are built: a bar with rate and time left."""

    def __init__(self, label: str = "motion tables", **kw: Any):
        super().__init__(**kw)
        self.label = label
        self._t0: float | None = None
        self.done = 0
        self.total = 0
        #: queries answered and left unanswered by the tables before this one that were cut short (time limit)
        self.built = self.left = 0
        self.finished = False

    def __call__(self, done: int, total: int) -> None:
        done, total = int(done), int(total)
        if not self.finished and self._t0 is not None and done < self.done and self.done < self.total:
            self.built += self.done  # counting again from 0: the table before ended cut short
            self.left += self.total - self.done
        if self.finished:
            if done >= total:
                return  # a repeated last report (two sources of the same count)
            self.finished, self._t0 = False, None  # a new build (e.g. the tables of a re-planning)
        if self._t0 is None:
            self._t0 = self.now()
        self.done, self.total = done, total
        if self.live:
            if self._bar is None:
                self._bar = _tqdm(self.stream, total=self.total, desc=self.label, unit=" options", leave=False)
            self._bar.total = self.total
            self._bar.n = self.done
            self._bar.refresh()
        elif self.done < self.total and self._due():
            self._print(self.line())
        if self.total and self.done >= self.total:
            self.finish()

    def line(self) -> str:
        """The compact form: done / total, percentage, rate and time left."""
        el = max(self.now() - (self._t0 or self.now()), 1e-9)
        pct = 100.0 * self.done / self.total if self.total else 0.0
        if self.done and self.done < self.total:
            rate = self.done / el
            return (f"{self.label}: {self.done}/{self.total} ({pct:.0f} %, {rate:.0f}/s, "
                    f"about {clock((self.total - self.done) / rate)} left)")
        return f"{self.label}: {self.done}/{self.total} ({pct:.0f} %)"

    def finish(self) -> None:
        """The tables are done: close the bar and print one closing line (total and time taken)."""
        if self.finished or self._t0 is None:
            return
        self.finished = True
        self._close_bar()
        left = self.left + max(self.total - self.done, 0)
        built, cut = (self.built + self.done, f" ({left} left unanswered at the time limit's share)") if left \
            else (self.total, "")
        self._print(f"{self.label}: {built} built in {clock(self.now() - self._t0)}{cut}")


class SolveStatus(_Display):
    """The ``progress`` callback of ``solve_cp``: a table bar, then one status line of the search.

    Call with the event dicts of the module docstring; :meth:`close` ends the line (the caller
    prints the summary after it). ``time_limit_s`` (s), when given, is shown as the remaining time.
    """

    def __init__(self, time_limit_s: float | None = None, **kw: Any):
        super().__init__(**kw)
        self.tables = TableBar(stream=self.stream, live=self.live, every_s=self.every_s, now=self.now)
        self.time_limit_s = time_limit_s
        self.last: dict | None = None
        self._shown_ttc: float | None = None
        self._shown: str | None = None

    def __call__(self, event: dict) -> None:
        stage = event.get("stage")
        if stage == "tables":
            self.tables(int(event["done"]), int(event["total"]))
        elif stage == "search":
            self.tables.finish()
            self.last = dict(event)
            self._show()

    def line(self) -> str:
        """The status line of the last search event."""
        e = self.last or {}
        ttc, bound, at = e.get("ttc_s"), e.get("bound_s"), e.get("improved_at_s")
        parts = [f"searching {clock(e.get('elapsed_s') or 0.0)}"
                 + (f" of {clock(self.time_limit_s)}" if self.time_limit_s else "")]
        parts.append("no verified plan yet" if ttc is None else f"best TTC {hmin(ttc)} h:min ({ttc:.0f} s)")
        if bound is not None:
            parts.append(f"lower bound {hmin(bound)} h:min")
        if ttc is not None and bound is not None and ttc > 0:
            parts.append(f"gap {100.0 * max(0.0, ttc - bound) / ttc:.1f} %")
        if at is not None:
            parts.append(f"last improved at {clock(at)}")
        return " | ".join(parts)

    def _show(self) -> None:
        text = self.line()
        if self.live:
            if self._bar is None:
                self._bar = _tqdm(self.stream, total=None, bar_format="{desc}", leave=True)
            self._bar.set_description_str(text, refresh=True)
            return
        ttc = (self.last or {}).get("ttc_s")
        improved = ttc is not None and (self._shown_ttc is None or ttc < self._shown_ttc - 1e-9)
        if improved or self._due():
            self._shown_ttc = ttc if ttc is not None else self._shown_ttc
            self._shown = text
            self._print(text)

    def close(self) -> None:
        """End the display: the last status line stays (printed once more in compact form if it changed)."""
        self.tables.finish()
        if self.live:
            self._close_bar()
        elif self.last is not None and self.line() != self._shown:
            self._print(self.line())


class RunStatus(_Display):
    """``progress(t_s, ttc_s)`` of a simulated run: simulated time against the TTC estimate (s)."""

    def __init__(self, planned_ttc_s: float | None = None, **kw: Any):
        super().__init__(**kw)
        self.planned_ttc_s = planned_ttc_s
        self.t_s = 0.0
        self.ttc_s = planned_ttc_s

    def __call__(self, t_s: float, ttc_s: float | None) -> None:
        self.t_s = float(t_s)
        if ttc_s is not None:
            self.ttc_s = float(ttc_s)
        if self.live:
            if self._bar is None:
                self._bar = _tqdm(self.stream, total=None, bar_format="{desc}", leave=False)
                self._drawn_at = None
            now = self.now()
            if self._drawn_at is None or now - self._drawn_at >= 0.2:  # redrawn 5 times a second at most
                self._bar.set_description_str(self.line(), refresh=True)
                self._drawn_at = now
        elif self._due():
            self._print(self.line())

    def line(self) -> str:
        """Simulated time, TTC estimate and (with a planned TTC) its change."""
        text = f"simulated {hmin(self.t_s)} h:min"
        if self.ttc_s is not None:
            pct = f", {100.0 * min(1.0, self.t_s / self.ttc_s):.0f} %" if self.ttc_s > 0 else ""
            text += f" of TTC estimate {hmin(self.ttc_s)} h:min{pct}"
        if self.planned_ttc_s is not None and self.ttc_s is not None:
            change = round(self.ttc_s - self.planned_ttc_s) or 0  # no "-0"
            text += f" (planned {hmin(self.planned_ttc_s)}, {change:+d} s)"
        return text

    def close(self) -> None:
        """End the display (the caller prints the run's summary after it)."""
        self._close_bar()


class Steps(_Display):
    """Done / total of a sweep (e.g. benches): :meth:`advance` after each step."""

    def __init__(self, total: int, label: str = "benches", **kw: Any):
        super().__init__(**kw)
        self.total, self.label, self.done = int(total), label, 0
        if self.live:
            self._bar = _tqdm(self.stream, total=self.total, desc=label, unit=" " + label, leave=False)

    def advance(self, what: str = "") -> None:
        """One more step done (``what``: its name, shown in the compact form)."""
        self.done += 1
        if self._bar is not None:
            self._bar.update(1)
        else:
            self._print(f"{self.label} {self.done}/{self.total} done" + (f" ({what})" if what else ""))

    def close(self) -> None:
        """End the display."""
        self._close_bar()
