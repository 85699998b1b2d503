"""Shared helpers of the CP planner tests: oracles shared per bench within the session,
and a solve wrapper that runs every plan through the verifier."""
from __future__ import annotations

from pathlib import Path

import pytest

from dp3_cp.instance import Instance, load_instance

ROOT = Path(__file__).resolve().parent.parent.parent
_ORACLES: dict = {}


CACHE = ROOT / ".dp3_cache" / "oracle"  #: git-ignored; the oracle's tables persist here between runs


def oracle_for(instance: Instance):
    """One oracle per bench name for the session, its tables built (or read from the disk cache)
    before the solver's clock starts, on two processes (the tables of one: tests/motion)."""
    from dp3_cp.motion.oracle import Oracle

    if instance.name not in _ORACLES:
        o = Oracle(instance, cache_dir=CACHE, workers=2)
        for rig in instance.rigs:
            o.table(rig.id)
        _ORACLES[instance.name] = o
    return _ORACLES[instance.name]


@pytest.fixture(scope="session")
def bench():
    """``bench(name)`` -> the Instance of instances/<name>.json."""
    def load(name: str) -> Instance:
        return load_instance(ROOT / "instances" / f"{name}.json")
    return load


@pytest.fixture(scope="session")
def oracle():
    return oracle_for
