"""The simulated world's actual durations: a seeded model of rock and machines.

Every draw comes from its own generator, seeded by the run's seed and the name
of what is drawn (``numpy.random.SeedSequence`` over a stable hash), so a
draw does not depend on the order in which the simulation asks for it: a
resumed run, or a run that re-plans, sees the same rock at the same hole.

* rock hardness per hole: a factor ``exp(noise * N(0, 1))`` on the drilling time;
* drilling noise per drill: a further factor ``max(0.5, 1 + noise/2 * N(0, 1))``;
* levelling / de-levelling: ``max(0.5, 1 + noise/2 * N(0, 1))`` times nominal;
* tramming slowdown per move: ``1 + |noise/2 * N(0, 1)|`` (>= 1, so a rig
  never trams faster than the planned speeds, which respect the rig model's).

With ``noise = 0`` every duration is nominal.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np


def _rng(seed: int, *names: str) -> np.random.Generator:
    digest = hashlib.sha256("\x1f".join(names).encode()).digest()
    words = [int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4)]
    return np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, *words]))


@dataclass(frozen=True)
class DurationModel:
    """Seeded actual durations; ``noise`` (dimensionless, e.g. 0.1) scales every random effect."""

    seed: int = 0
    noise: float = 0.0

    def hardness(self, hole: str) -> float:
        """Rock hardness factor (dimensionless) of a hole; 1 is the nominal rock."""
        if self.noise <= 0:
            return 1.0
        return float(np.exp(self.noise * _rng(self.seed, "hardness", hole).standard_normal()))

    def activity_s(self, rig: str, hole: str, kind: str, nominal_s: float) -> float:
        """Actual duration (s) of ``kind`` (level, drill, delevel) of ``rig`` at ``hole``."""
        if self.noise <= 0:
            return float(nominal_s)
        f = max(0.5, 1.0 + 0.5 * self.noise * _rng(self.seed, kind, rig, hole).standard_normal())
        if kind == "drill":
            f *= self.hardness(hole)
        return float(nominal_s * f)

    def tram_factor(self, rig: str, origin: str, dest: str) -> float:
        """Slowdown factor (>= 1) on the planned driving times of the move ``origin -> dest``."""
        if self.noise <= 0:
            return 1.0
        return float(1.0 + abs(0.5 * self.noise * _rng(self.seed, "tram", rig, origin, dest).standard_normal()))
