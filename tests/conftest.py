"""Shared fixtures: paths of the repository's data folders."""
from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def instances_dir() -> Path:
    return ROOT / "instances"


@pytest.fixture(scope="session")
def models_dir() -> Path:
    return ROOT / "models"
