"""Persistence of transition tables: one ``.npz`` file per table part in a cache folder.

A part is keyed by a SHA-256 hash of everything its answers depend on: the
geofence, obstacles, targets, heading grid and heading rules of the instance,
the rig model, the oracle's and planner's parameters and a format version (and,
for a rig's start/park part, its poses). A changed bench or model gives another
key, so a stale file is never read. Files hold flat arrays (paths concatenated,
sweep polygons as shapely ragged arrays) so that a table of tens of thousands of
transitions loads in well under a second; unreadable files are ignored and
rebuilt. Cache files are the oracle's own, so they are written atomically
rather than through ``validate.write_json``.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import tempfile
from pathlib import Path

import numpy as np
import shapely
from shapely import GeometryType

from ..instance import RigModel
from .api import Endpoint
from .oracle import LazyTransition

VERSION = 3  #: bump when planner output or the file layout changes


def _instance_doc(oracle) -> dict:
    inst = oracle.instance
    return {
        "geofence": [list(p) for p in inst.geofence],
        "obstacles": [[list(p) for p in o] for o in inst.obstacles],
        "targets": [[t.id, t.x, t.y] for t in inst.targets],
        "settings": inst.settings.to_json(),
        "headings": {k: list(v) for k, v in sorted(inst.rules.headings.items())},
    }


def part_key(oracle, model: RigModel, rig_id: str | None = None) -> str:
    """Hash of what a table part depends on (hex)."""
    doc = {"version": VERSION, "instance": _instance_doc(oracle), "model": model.to_json(),
           "oracle": dataclasses.asdict(oracle.params), "planner": dataclasses.asdict(oracle.planner_params)}
    if rig_id is not None:
        rig = oracle.instance.rig(rig_id)
        doc["rig"] = {"id": rig_id, "start": rig.start.to_json(), "park": rig.park.to_json()}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def part_file(oracle, model: RigModel, rig_id: str | None = None) -> Path:
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", oracle.instance.name or "instance")
    what = f"rig-{re.sub(r'[^A-Za-z0-9_.-]+', '_', rig_id)}" if rig_id else "holes"
    return oracle.cache_dir / f"{name}-{model.name}-{what}-{part_key(oracle, model, rig_id)[:20]}.npz"


def _ep(e: Endpoint) -> list:
    return [e.kind, e.ref, e.heading]


def _save(path: Path, transitions: dict, dwell: dict | None, stats: dict, target_ids: list[str]) -> None:
    index = {t: k for k, t in enumerate(target_ids)}
    trs = list(transitions.values())
    meta = {"endpoints": [[_ep(t.origin), _ep(t.dest)] for t in trs], "families": [t.family for t in trs],
            "stats": stats, "dwell": [_ep(e) for e in (dwell or {})]}
    from .oracle import sweep_arrays
    n_path = np.array([len(t.path) for t in trs], dtype=np.int64)
    ragged = [sweep_arrays(t) for t in trs]
    n_sweep = np.array([len(r[0]) for r in ragged], dtype=np.int64)
    arrays = {
        "duration": np.array([t.duration_s for t in trs]),
        "length": np.array([t.length_m for t in trs]),
        "cusps": np.array([t.cusps for t in trs], dtype=np.int64),
        "n_path": n_path,
        "paths": np.concatenate([t.path for t in trs]) if trs else np.zeros((0, 5)),
        "n_sweep": n_sweep,
        "sweep_times": np.concatenate([t.sweep_times for t in trs]) if trs else np.zeros((0, 2)),
        "n_touch": np.array([len(t.touches) for t in trs], dtype=np.int64),
        "touches": np.array([index[h] for t in trs for h in sorted(t.touches)], dtype=np.int64),
    }
    arrays["poly_nverts"] = np.concatenate([r[0] for r in ragged]).astype(np.int64) if trs else np.zeros(0, int)
    arrays["poly_coords"] = np.concatenate([r[1] for r in ragged]) if trs else np.zeros((0, 2))
    if dwell is not None:
        arrays["n_dwell"] = np.array([len(v) for v in dwell.values()], dtype=np.int64)
        arrays["dwell"] = np.array([index[h] for v in dwell.values() for h in sorted(v)], dtype=np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    os.close(fd)
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _load(path: Path, target_ids: list[str]) -> tuple[dict, dict | None, dict] | None:
    if not path.is_file():
        return None
    try:
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            arr = {k: z[k] for k in z.files if k != "meta"}
    except (OSError, ValueError, KeyError):
        return None
    n = len(meta["endpoints"])
    po = np.concatenate([[0], np.cumsum(arr["n_path"])])
    so = np.concatenate([[0], np.cumsum(arr["n_sweep"])])
    to = np.concatenate([[0], np.cumsum(arr["n_touch"])])
    polys = _Polygons(arr["poly_nverts"], arr["poly_coords"])
    paths, stimes, touches = arr["paths"], arr["sweep_times"], arr["touches"]
    dur, length, cusps = arr["duration"].tolist(), arr["length"].tolist(), arr["cusps"].tolist()
    transitions = {}
    for k in range(n):
        (o, d) = meta["endpoints"][k]
        origin, dest = Endpoint(*o), Endpoint(*d)
        transitions[(origin, dest)] = LazyTransition(
            origin=origin, dest=dest, duration_s=dur[k], length_m=length[k], cusps=int(cusps[k]),
            path=paths[po[k]:po[k + 1]], sweeps=_Slice(polys, int(so[k]), int(so[k + 1])),
            sweep_times=stimes[so[k]:so[k + 1]],
            touches=frozenset(target_ids[i] for i in touches[to[k]:to[k + 1]]), family=meta["families"][k])
    dwell = None
    if "n_dwell" in arr:
        do = np.concatenate([[0], np.cumsum(arr["n_dwell"])])
        dwell = {Endpoint(*e): frozenset(target_ids[i] for i in arr["dwell"][do[k]:do[k + 1]])
                 for k, e in enumerate(meta["dwell"])}
    return transitions, dwell, meta["stats"]


class _Polygons:
    """All sweep polygons of a file, built at once on first use."""

    def __init__(self, nverts: np.ndarray, coords: np.ndarray):
        self.nverts, self.coords = nverts, coords
        self.start = np.concatenate([[0], np.cumsum(nverts)])
        self._polys = None

    def polys(self) -> np.ndarray:
        if self._polys is None:
            self._polys = shapely.from_ragged_array(GeometryType.POLYGON, self.coords,
                                                    (self.start, np.arange(len(self.nverts) + 1)))
        return self._polys


class _Slice:
    """The sweeps of one transition: polygons ``a:b`` of a :class:`_Polygons`."""

    __slots__ = ("src", "a", "b")

    def __init__(self, src: _Polygons, a: int, b: int):
        self.src, self.a, self.b = src, a, b

    def __call__(self) -> tuple:
        return tuple(self.src.polys()[self.a:self.b])

    def ragged(self) -> tuple[np.ndarray, np.ndarray]:
        s = self.src
        return s.nverts[self.a:self.b], s.coords[s.start[self.a]:s.start[self.b]]


def _ids(oracle) -> list[str]:
    return [t.id for t in oracle.instance.targets]


def save_hole_part(oracle, model: RigModel, part: dict) -> None:
    _save(part_file(oracle, model), part["transitions"], part["dwell"], part["stats"], _ids(oracle))


def load_hole_part(oracle, model: RigModel) -> dict | None:
    got = _load(part_file(oracle, model), _ids(oracle))
    if got is None or got[1] is None:
        return None
    return {"transitions": got[0], "dwell": got[1], "stats": got[2]}


def save_rig_part(oracle, rig_id: str, part: dict) -> None:
    _save(part_file(oracle, oracle.model_of(rig_id), rig_id), part["transitions"], None, part["stats"],
          _ids(oracle))


def load_rig_part(oracle, rig_id: str) -> dict | None:
    got = _load(part_file(oracle, oracle.model_of(rig_id), rig_id), _ids(oracle))
    if got is None:
        return None
    return {"transitions": got[0], "stats": got[2]}
