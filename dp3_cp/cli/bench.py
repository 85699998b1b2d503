"""``dp3 bench KIND ...``: benchmarks, one module per kind in :mod:`dp3_cp.bench`.

Each module ``dp3_cp.bench.<kind>`` exposes ``register(subparsers)``, adding its
parser and setting ``func(args) -> int``. Benchmarks print their figures and
write tables; speed goals are shown here, never asserted in tests.
"""
from __future__ import annotations

import argparse
import importlib

#: benchmark modules in dp3_cp.bench, in the order ``dp3 bench --help`` lists them
BENCHES: list[str] = ["verify", "stn", "delays", "solve", "oracle", "compare", "corpus", "robust"]


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("bench", help="run a benchmark (oracle, solve, compare, corpus, robust, stn, delays, verify)")
    kinds = parser.add_subparsers(dest="bench", metavar="KIND")
    kinds.required = True
    for name in BENCHES:
        importlib.import_module(f"dp3_cp.bench.{name}").register(kinds)
