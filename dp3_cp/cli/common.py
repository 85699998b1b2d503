"""Helpers shared by the subcommands: output paths that are never overwritten silently."""
from __future__ import annotations

import argparse
import re
from pathlib import Path

from ..errors import OutputExistsError


def add_force(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--force", action="store_true", help="replace output files that already exist")


def output_path(path: str | Path, force: bool) -> Path:
    """``path`` as a Path, after checking it may be written (raises OutputExistsError)."""
    p = Path(path)
    if p.exists() and not force:
        raise OutputExistsError(str(p))
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


_ROLE = re.compile(r":(?:mod|func|class|meth|attr|data):`~?([^`]+)`")


def help_text(doc: str) -> str:
    """A module docstring as plain text for ``--help``: reST literals ``x`` and roles such as
    :func:`~a.b` shown as x and b."""
    def role(m: re.Match) -> str:
        name = m.group(1)
        return name.rsplit(".", 1)[-1] if m.group(0).count("~") else name
    return _ROLE.sub(role, doc).replace("``", "")
