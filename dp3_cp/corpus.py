"""The generality corpus: seeded benches unlike the bundled ones (``dp3 generate --corpus DIR --seed N``).

:func:`corpus_params` draws, from one seed, the parameters of every bench of the
corpus (:data:`RECIPES`: how many benches stress each feature); each bench also
draws secondary features (rotation to any angle, rigs on several sides, jitter,
rules, wider spacing), so features combine. A draw whose bench cannot be built
(no room for a pose, too few random holes) or, for a bench meant to be feasible,
fails :func:`dp3_cp.check.check_instance`, is drawn again from the same stream,
so the corpus depends on the seed alone. :func:`write_corpus` writes the
instances (coordinates rounded to mm) and ``index.json`` (holes, rigs, features,
expected outcome of each bench). Every bench records its parameters, so ``dp3
generate --from FILE`` rebuilds it.
"""
from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from .check import check_instance
from .errors import InputError, OutputExistsError
from .generate import GeneratorParams, Margins, generate, instance_doc
from .instance import Instance
from .validate import write_json

#: (primary feature, number of benches); the order is the corpus order
RECIPES: tuple[tuple[str, int], ...] = (
    ("rotated", 5), ("curved", 5), ("l_fence", 5), ("obstacles", 5), ("random", 5), ("rules", 5),
    ("corner_starts", 5), ("side_starts", 4), ("large", 4),
    ("infeasible_forbidden_hole", 1), ("infeasible_park_blocked", 1), ("infeasible_walled_in", 1),
    ("tiny", 4), ("small_rigs", 4))  # new recipes appended last, so that the benches before keep their draws
SMALL_MODELS = ("smartroc-d65", "smartroc-t45")  #: small-hole rigs (89-165 mm) of the small_rigs benches
ATTEMPTS = 40  #: draws per bench before giving up
INDEX = "index.json"


def features(p: GeneratorParams, inst: Instance) -> list[str]:
    """The feature tags of a generated bench (docs/CORPUS.md lists them)."""
    out = []
    if p.rotation_deg % 90:
        out.append("rotated")
    if p.arc_radius:
        out.append("curved")
    if p.fence_notches:
        out.append("l_fence")
    if p.obstacles:
        out.append("obstacles")
    if p.pattern == "random":
        out.append("random")
    if p.jitter:
        out.append("jitter")
    if not inst.rules.is_empty():
        out.append("rules")
    sides = set(p.start_sides or ("ends",)) | set(p.park_sides)
    if any("-" in s for s in sides):
        out.append("corner_starts")
    if sides & {"starts", "first", "last"}:
        out.append("side_starts")
    if {"starts", "ends"} <= sides:
        out.append("both_ends")
    if len(inst.rigs) >= 4:
        out.append("many_rigs")
    if len(inst.targets) >= 150:
        out.append("large")
    if p.infeasible:
        out.append(f"infeasible_{p.infeasible}")
    if set(p.models) & set(SMALL_MODELS):
        out.append("small_rigs")
    return out


def _rows(rng: np.random.Generator, lo: int, hi: int) -> tuple[int, ...]:
    """Holes per row for a total in [lo, hi]: 2-16 rows of 3-25 holes, the odd rows one shorter at times."""
    while True:
        rows = int(rng.integers(2, 17 if hi > 150 else 9))
        per = int(rng.integers(3, 26 if hi > 150 else 15))
        short = bool(rng.random() < 0.4)
        hpr = tuple(per - (short and k % 2 == 1) for k in range(rows))
        if lo <= sum(hpr) <= hi:
            return hpr


def _sides(rng: np.random.Generator, kind: str, rigs: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    corners = ["ends-first", "ends-last", "starts-first", "starts-last"]
    if kind == "corner":
        starts = tuple(rng.permutation(corners)[:min(rigs, 4)].tolist())
        parks = starts if rng.random() < 0.5 else tuple(rng.permutation(corners)[:min(rigs, 4)].tolist())
    elif kind == "side":
        pool = ["starts", "first", "last", "ends"]
        starts = tuple(rng.permutation(pool)[:max(1, min(rigs, int(rng.integers(1, 4))))].tolist())
        parks = starts if rng.random() < 0.6 else tuple(rng.permutation(pool)[:len(starts)].tolist())
    elif kind == "both_ends":
        starts, parks = ("ends", "starts"), ()
    else:
        starts, parks = ("ends",), ()
    return starts, parks


def _margins(starts: tuple[str, ...], parks: tuple[str, ...], rng: np.random.Generator, pose_side: float = 40.0,
             others: tuple[float, ...] = (16.0, 17.0, 18.0, 20.0)) -> Margins:
    """``pose_side`` m on every side where poses sit (corners: both sides), one of ``others`` elsewhere
    (Pit Viper sizes by default)."""
    used = set(starts) | set(parks) or {"ends"}
    wide = {part for s in used for part in s.split("-")}
    m = {side: pose_side if key in wide else float(rng.choice(others))
         for side, key in (("x_min", "starts"), ("x_max", "ends"), ("y_min", "first"), ("y_max", "last"))}
    return Margins(**m)


def _draw(rng: np.random.Generator, primary: str, name: str, seed: int) -> GeneratorParams:
    """One random draw of a bench's parameters with ``primary`` as its main feature."""
    large = primary == "large"
    infeasible = primary.removeprefix("infeasible_") if primary.startswith("infeasible_") else ""
    tiny = primary == "tiny"
    small = primary == "small_rigs"
    hpr = (_rows(rng, 150, 400) if large else _rows(rng, 12, 30) if infeasible else _rows(rng, 4, 8) if tiny
           else _rows(rng, 20, 90) if small else _rows(rng, 10, 120))
    n = sum(hpr)
    top = min(6, max(1, n // 8))
    rigs = int(rng.integers(3, 7)) if large else 1 + int(rng.binomial(top - 1, 0.45)) if top > 1 else 1
    if tiny:
        rigs = 1 + int(rng.random() < 0.5)
    if primary == "rules" and rigs < 2:
        rigs = 2
    side_kind = {"corner_starts": "corner", "side_starts": "side"}.get(
        primary, str(rng.choice(["ends", "both_ends", "side", "corner"], p=[0.25, 0.35, 0.25, 0.15])))
    starts, parks = _sides(rng, side_kind, rigs)
    wide = rng.random() < 0.3
    p = GeneratorParams(
        name=name, holes_per_row=hpr, rigs=rigs, seed=seed, decimals=3,
        spacing=float(rng.choice([17.0, 18.0])) if wide else 16.0, burden=float(rng.choice([14.5, 15.0])) if wide else 14.0,
        pattern=str(rng.choice(["staggered", "square"])),
        jitter=float(np.round(rng.uniform(0.1, 0.5), 2)) if rng.random() < 0.3 else 0.0,
        rotation_deg=float(np.round(rng.uniform(-180, 180), 1)) if (primary == "rotated" or rng.random() < 0.5) else 0.0,
        start_sides=starts, park_sides=parks, margins=_margins(starts, parks, rng), infeasible=infeasible)
    w = p.spacing * (max(hpr) - 1)
    h = p.burden * (len(hpr) - 1)
    if primary == "random":
        p = replace(p, pattern="random", min_spacing=float(rng.choice([15.0, 16.0, 17.0])))
    if primary == "curved" or (primary in ("large", "tiny") and rng.random() < 0.3):
        sweep = math.radians(float(rng.uniform(30.0, 110.0)))
        radius = max(w / sweep, 60.0)
        sign = -1.0 if (rng.random() < 0.4 and h / radius < 0.15) else 1.0
        p = replace(p, arc_radius=float(np.round(sign * radius, 1)))
    if primary == "l_fence" or (primary == "curved" and rng.random() < 0.3):
        # an L shape: the quadrant beyond a point inside the pattern, towards one corner, cut away
        fx, fy = float(rng.uniform(0.35, 0.6)), float(rng.uniform(0.35, 0.6))
        sx, sy, big = int(rng.integers(2)), int(rng.integers(2)), 1000.0
        x0, x1 = (w * (1 - fx), w + big) if sx else (-big, w * fx)
        y0, y1 = (h * (1 - fy), h + big) if sy else (-big, h * fy)
        notch = tuple((float(np.round(a, 3)), float(np.round(b, 3))) for a, b in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))
        p = replace(p, fence_notches=(notch,), hole_clearance=16.0)
    if primary == "obstacles" or (primary == "large" and rng.random() < 0.5):
        obs = []
        for _ in range(int(rng.integers(1, 4))):
            cx, cy = float(rng.uniform(0.15, 0.85) * w), float(rng.uniform(0.15, 0.85) * h)
            a = math.radians(float(rng.uniform(0, 180)))
            lx, ly = 7.5, 3.0  # parked equipment, 15 x 6 m
            ring = tuple((float(np.round(cx + u * lx * math.cos(a) - v * ly * math.sin(a), 3)),
                          float(np.round(cy + u * lx * math.sin(a) + v * ly * math.cos(a), 3)))
                         for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1)))
            obs.append(ring)
        p = replace(p, obstacles=tuple(obs), hole_clearance=max(p.hole_clearance, float(rng.choice([6.0, 8.0]))))
    if primary == "rules" or (rng.random() < 0.2 and not infeasible):
        auto = {"drill_last": int(rng.integers(1, 3)), "headings": int(rng.integers(2, 7))}
        if p.rigs >= 2:
            auto["forbid"] = int(rng.integers(3, 11))
        p = replace(p, auto_rules=auto)
    if infeasible == "walled_in":
        p = replace(p, holes_per_row=tuple(max(k, 6) for k in p.holes_per_row))
    if small:  # a SmartROC-class fleet on a 3-4.5 m pattern of shallow holes; room for its 11-12 m rigs
        p = replace(p, models=(str(rng.choice(SMALL_MODELS)),), spacing=float(rng.choice([3.5, 4.0, 4.5])),
                    burden=float(rng.choice([3.0, 3.5, 4.0])), depth=float(rng.choice([6.0, 8.0, 10.0, 12.0])),
                    rig_gap=6.0, margins=_margins(starts, parks, rng, 24.0, (8.0, 9.0, 10.0)))
    return p


def corpus_params(seed: int = 0) -> list[GeneratorParams]:
    """The parameters of every corpus bench, drawn from ``seed`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    out: list[GeneratorParams] = []
    k = 0
    for primary, count in RECIPES:
        for _ in range(count):
            k += 1
            for attempt in range(ATTEMPTS):
                p = _draw(rng, primary, f"c{k:02d}_{primary}", seed * 1000 + k * 50 + attempt)
                try:
                    inst = generate(p)
                except InputError:
                    continue
                # feasible and walled-in benches pass dp3 check; the other defects are found by it
                if not p.infeasible and len(inst.targets) < {"large": 150, "tiny": 4}.get(primary, 10):
                    continue
                if bool(check_instance(inst)) != (p.infeasible in ("forbidden_hole", "park_blocked")):
                    continue
                out.append(replace(p, name=f"{p.name}_{len(inst.targets)}h{len(inst.rigs)}r"))
                break
            else:
                raise RuntimeError(f"corpus bench {k} ({primary}): no buildable draw in {ATTEMPTS} attempts")
    return out


def write_corpus(folder: str | Path, seed: int = 0, *, force: bool = False) -> list[dict[str, Any]]:
    """Write every corpus bench and ``index.json`` to ``folder``; refuses to replace files without ``force``.
    Returns the index entries."""
    folder = Path(folder)
    params = corpus_params(seed)
    paths = [folder / f"{p.name}.json" for p in params] + [folder / INDEX]
    if not force:
        existing = [str(q) for q in paths if q.exists()]
        if existing:
            raise OutputExistsError(existing[0])
    folder.mkdir(parents=True, exist_ok=True)
    index = []
    for p in params:
        inst = generate(p)
        write_json(instance_doc(inst), folder / f"{p.name}.json", overwrite=True)
        index.append({"name": p.name, "file": f"{p.name}.json", "holes": len(inst.targets), "rigs": len(inst.rigs),
                      "features": features(p, inst), "expected": "infeasible" if p.infeasible else "feasible",
                      "defect": p.infeasible or None})
    doc = {"format": "dp3-corpus-index/1", "seed": seed,
           "command": f"dp3 generate --corpus {folder} --seed {seed}", "benches": index}
    write_json(doc, folder / INDEX, overwrite=True)
    return index


def load_index(folder: str | Path) -> list[dict[str, Any]]:
    """The entries of a corpus folder's ``index.json`` (empty when there is none)."""
    f = Path(folder) / INDEX
    if not f.exists():
        return []
    return list(json.loads(f.read_text(encoding="utf-8")).get("benches", []))
