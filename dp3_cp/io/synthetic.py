"""Realistic drill plans for tests and benchmarks: the kind of pattern a mine's software hands over.

:func:`pattern_holes` lays out a staggered pattern of about ``n`` holes in a
mine grid: rows ``burden`` m apart running at a compass ``bearing``, holes
``spacing`` m apart along them, row lengths varying so that the outline is
irregular (a bench's crest is not a rectangle), collars jittered by a few
decimetres as surveyed collars are, depths 6-14 m following a gently sloping
floor, bit diameters from ``diameters``, a few holes marked drilled.
:func:`write_pattern_iredes` writes it as an Epiroc Surface Manager style
DRPPlan (:func:`dp3_cp.io.iredes.iredes_document`, valid checksum). Both are
deterministic for a seed (numpy's generator).

    python3 -c "from dp3_cp.io.synthetic import write_pattern_iredes; write_pattern_iredes('p600.xml', 600)"
"""
from __future__ import annotations

import math
from datetime import datetime, timezone
from pathlib import Path
from typing import Sequence

import numpy as np

from .holes import Hole
from .iredes import write_iredes

FIXED_DATE = datetime(2026, 3, 2, 7, 15, tzinfo=timezone.utc)  #: file dates of generated plans (reproducible)


def pattern_holes(n: int, *, spacing: float = 6.0, burden: float = 5.2, bearing: float = 147.0,
                  origin: tuple[float, float] = (512000.0, 7012000.0), elevation: float = 1245.0,
                  diameters: Sequence[float] = (165.0,), drilled: int = 0, seed: int = 0,
                  prefix: str = "") -> list[Hole]:
    """About ``n`` holes (exactly ``n``) of a staggered pattern, ids ``<prefix><row letter(s)><number>``."""
    rng = np.random.default_rng(seed)
    rows = max(1, round(math.sqrt(n * spacing / burden) * 0.8))
    base = n / rows
    lengths = np.maximum(2, np.round(base * (1 + 0.25 * np.sin(np.linspace(0, math.pi, rows)) - 0.12
                                             + rng.uniform(-0.08, 0.08, rows))).astype(int))
    while lengths.sum() != n:  # adjust the longest / shortest rows to hit n exactly
        k = int(np.argmax(lengths)) if lengths.sum() > n else int(np.argmin(lengths))
        lengths[k] += -1 if lengths.sum() > n else 1
    shift = rng.uniform(-1.5, 1.5, rows)  # ragged row starts, in spacings
    brg = math.radians(bearing)
    along = np.array([math.sin(brg), math.cos(brg)])  # compass bearing -> (east, north)
    across = np.array([-along[1], along[0]])
    holes: list[Hole] = []
    for r, count in enumerate(lengths):
        row_id = _row_name(r)
        for c in range(int(count)):
            s = (c + shift[r] + (0.5 if r % 2 else 0.0)) * spacing
            p = np.asarray(origin) + s * along + r * burden * across + rng.normal(0.0, 0.15, 2)
            depth = float(np.clip(10.0 + 2.5 * math.sin(s / 40.0) + r * 0.08 + rng.normal(0, 0.3), 6.0, 14.0))
            holes.append(Hole(f"{prefix}{row_id}{c + 1}", float(p[0]), float(p[1]),
                              round(elevation + rng.normal(0, 0.05), 3), round(depth, 2), "",
                              diameter_mm=float(rng.choice(diameters)), type="Production",
                              status="Undrilled", dip_deg=90.0))
    for k in rng.choice(len(holes), size=min(drilled, len(holes)), replace=False):
        h = holes[int(k)]
        holes[int(k)] = Hole(h.id, h.x, h.y, h.z, h.depth, h.where, h.diameter_mm, h.type, "Drilled", h.dip_deg)
    return holes


def _row_name(r: int) -> str:
    """0 -> A, 25 -> Z, 26 -> AA."""
    name = ""
    r += 1
    while r:
        r, m = divmod(r - 1, 26)
        name = chr(65 + m) + name
    return name


def write_pattern_iredes(path: str | Path, n: int, *, overwrite: bool = False, **kwargs) -> Path:
    """Write :func:`pattern_holes` (``n`` holes, keywords passed on) as a Surface Manager style DRPPlan."""
    p = Path(path)
    holes = pattern_holes(n, **kwargs)
    return write_iredes(holes, p, overwrite=overwrite, plan_id=p.stem, comment=f"{n} holes, generated",
                        created=FIXED_DATE)
