"""Error types and the exit codes of the ``dp3`` command line.

Every error a user can cause (a bad file, an infeasible bench, an output that
would overwrite a file) is one of these, carrying a message that names the
file, the key path and what was expected. The CLI maps them to exit codes;
library callers catch them like any exception.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class ExitCode(IntEnum):
    """Exit codes shared by every ``dp3`` subcommand."""

    OK = 0
    VIOLATIONS = 1  #: ``dp3 verify``: the plan breaks at least one rule
    INVALID_INPUT = 2  #: a file is not valid (not JSON, a key missing or mistyped, ...)
    INFEASIBLE = 3  #: the bench cannot be solved (a hole with no heading, ...)
    NO_PLAN = 4  #: no verified plan was found within the time limit
    OUTPUT_EXISTS = 5  #: an output file exists and ``--force`` was not given
    STALLED = 6  #: ``dp3 simulate``: the run did not finish (rigs waiting on each other)


@dataclass(frozen=True)
class Problem:
    """One problem found in an input file: ``file: key.path: message``."""

    file: str
    path: str
    message: str

    def __str__(self) -> str:
        where = f"{self.file}: " if self.file else ""
        key = f"{self.path}: " if self.path else ""
        return f"{where}{key}{self.message}"


class Dp3Error(Exception):
    """Base class of the errors dp3_cp raises on user input."""

    exit_code: ExitCode = ExitCode.INVALID_INPUT


class InputError(Dp3Error):
    """An input file is invalid; ``problems`` lists every problem found."""

    exit_code = ExitCode.INVALID_INPUT

    def __init__(self, problems: list[Problem] | Problem | str):
        if isinstance(problems, (Problem, str)):
            problems = [problems if isinstance(problems, Problem) else Problem("", "", problems)]
        self.problems: list[Problem] = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class InfeasibleError(Dp3Error):
    """The bench has no solution; ``reasons`` name the holes or rigs at fault."""

    exit_code = ExitCode.INFEASIBLE

    def __init__(self, reasons: list[str] | str):
        self.reasons: list[str] = [reasons] if isinstance(reasons, str) else list(reasons)
        super().__init__("\n".join(self.reasons))


class OutputExistsError(Dp3Error):
    """Writing would overwrite an existing file without ``force``."""

    exit_code = ExitCode.OUTPUT_EXISTS

    def __init__(self, path: str):
        self.path = path
        super().__init__(f"{path}: file exists; pass --force to replace it (or overwrite=True from Python)")


class SimulationStalled(Dp3Error):
    """A simulated run did not finish within its tick budget (a deadlock, or a stop longer than the budget)."""

    exit_code = ExitCode.STALLED
