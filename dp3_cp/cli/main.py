"""Entry point of ``dp3``: builds the argument parser from the subcommand modules.

Each subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func(args) -> int``.
Errors raised on user input (:class:`~dp3_cp.errors.Dp3Error`) are printed as
one line per problem and turned into the exit codes of
:class:`~dp3_cp.errors.ExitCode`; nothing the user types ends in a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import Dp3Error, ExitCode, InfeasibleError, InputError

#: subcommand modules, in the order ``dp3 --help`` lists them
COMMANDS: list[str] = ["bench", "generate", "check", "plot", "importer", "export", "verify", "solve", "simulate", "path", "robust"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dp3", description="Drill pattern planning for fleets of autonomous blast-hole drill rigs.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"{__package__}.{name}").register(sub)
    return parser


def report(exc: Dp3Error) -> int:
    """Print a user-input error to stderr; return its exit code."""
    if isinstance(exc, InputError):
        for p in exc.problems:
            print(f"error: {p}", file=sys.stderr)
    elif isinstance(exc, InfeasibleError):
        print("infeasible bench:", file=sys.stderr)
        for reason in exc.reasons:
            print(f"  {reason}", file=sys.stderr)
    else:
        print(f"error: {exc}", file=sys.stderr)
    return int(exc.exit_code)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except Dp3Error as exc:
        return report(exc)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return int(ExitCode.OK)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
