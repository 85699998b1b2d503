"""Every ``dp3`` subcommand's --help is plain text: no reST literals or roles from the docstrings."""
from __future__ import annotations

import argparse

from dp3_cp.cli.common import help_text
from dp3_cp.cli.main import build_parser


def _parsers(parser: argparse.ArgumentParser, name: str = "dp3"):
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _parsers(sub, f"{name} {sub_name}")


def test_help_text_strips_markup():
    doc = "``dp3 x``: see :func:`~dp3_cp.cp.solve_cp` and :mod:`dp3_cp.generate`."
    assert help_text(doc) == "dp3 x: see solve_cp and dp3_cp.generate."


def test_every_subcommand_help_is_plain():
    seen = []
    for name, p in _parsers(build_parser()):
        text = p.format_help()
        assert "``" not in text and ":func:`" not in text and ":mod:`" not in text, name
        seen.append(name)
    assert {"dp3 solve", "dp3 bench solve", "dp3 bench stn", "dp3 simulate"} <= set(seen)
