"""Persistence of transition tables: one ``.npz`` file per table part in a cache folder.

A part is keyed by a SHA-256 hash of everything its answers depend on: the
geofence, obstacles, targets, heading grid and heading rules of the instance,
the rig model, the oracle's and planner's parameters and a format version (and,
for a rig's start/park part, its poses). A changed bench or model gives another
key, so a stale file is never read. Files hold flat arrays, no pickled objects:
per transition its duration, length, cusps, touched piles and its *word* (the
segments ``gear, alpha, length`` it is made of, concatenated); paths and sweep
polygons are derived from the word when a caller first reads them (the same
sampling the oracle checked), and transitions with equal words share one
derivation. A table of tens of thousands of transitions is a few MiB and loads
in a fraction of a second; unreadable files are ignored and rebuilt. Cache files are the oracle's own, so they are written atomically
rather than through ``validate.write_json``.
"""
from __future__ import annotations

import dataclasses
import gc
import hashlib
import json
import os
import re
import tempfile
from pathlib import Path

import numpy as np
from ..instance import RigModel
from .api import Endpoint
from .lazy import LazyTransition, Placed, Word

VERSION = 6  #: bump when planner output or the file layout changes (6: tables plan off-grid poses exactly)


def _instance_doc(oracle) -> dict:
    inst = oracle.instance
    doc = {
        "geofence": [list(p) for p in inst.geofence],
        "obstacles": [[list(p) for p in o] for o in inst.obstacles],
        "targets": [[t.id, t.x, t.y] for t in inst.targets],
        "settings": inst.settings.to_json(),
        "headings": {k: list(v) for k, v in sorted(inst.rules.headings.items())},
    }
    piles = oracle.start_piles()
    if piles:  # rigs starting on a drilled hole: their piles are in every table (absent: keys as before)
        doc["start_piles"] = [[rid, p.x, p.y] for rid, p in sorted(piles.items())]
    return doc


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


def _word_rows(word: Word) -> np.ndarray:
    segs = word.segments
    if isinstance(segs, np.ndarray):
        return segs
    return np.array([(sg.gear, sg.alpha, sg.length) for sg in segs], dtype=float).reshape(-1, 3)


def _save(path: Path, transitions: dict, dwell: dict | None, stats: dict, target_ids: list[str],
          none: list[tuple[Endpoint, Endpoint]] = ()) -> None:
    """Write a part; ``none``: the queries answered with no motion, of a part cut short (to resume it)."""
    index = {t: k for k, t in enumerate(target_ids)}
    trs = list(transitions.values())
    eps: dict[Endpoint, int] = {}
    fams: dict[str, int] = {}
    for t in trs:
        eps.setdefault(t.origin, len(eps))
        eps.setdefault(t.dest, len(eps))
        fams.setdefault(t.family, len(fams))
    none_ix = [[eps.setdefault(a, len(eps)), eps.setdefault(b, len(eps))] for a, b in none]
    meta = {"endpoints": [_ep(e) for e in eps], "families": list(fams),
            "stats": stats, "dwell": [_ep(e) for e in (dwell or {})], "none": none_ix}
    rows = [_word_rows(t.__dict__["_src"].word) for t in trs]
    arrays = {
        "origin": np.array([eps[t.origin] for t in trs], dtype=np.int64),
        "dest": np.array([eps[t.dest] for t in trs], dtype=np.int64),
        "family": np.array([fams[t.family] for t in trs], dtype=np.int64),
        "duration": np.array([t.duration_s for t in trs]),
        "length": np.array([t.length_m for t in trs]),
        "cusps": np.array([t.cusps for t in trs], dtype=np.int64),
        "n_seg": np.array([len(r) for r in rows], dtype=np.int64),
        "segments": np.concatenate(rows) if trs else np.zeros((0, 3)),
        "n_touch": np.array([len(t.touches) for t in trs], dtype=np.int64),
        "touches": np.array([index[h] for t in trs for h in sorted(t.touches)], dtype=np.int64),
    }
    if dwell is not None:
        arrays["n_dwell"] = np.array([len(v) for v in dwell.values()], dtype=np.int64)
        arrays["dwell"] = np.array([index[h] for v in dwell.values() for h in sorted(v)], dtype=np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    os.close(fd)
    try:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **arrays)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _load(oracle, model: RigModel, path: Path) -> tuple[dict, dict | None, dict, list] | None:
    if not path.is_file():
        return None
    try:
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            arr = {k: z[k] for k in z.files if k != "meta"}
        return _parse(oracle, model, meta, arr)
    except (OSError, ValueError, KeyError, TypeError, IndexError):  # unreadable: rebuilt by the caller
        return None


def _parse(oracle, model: RigModel, meta: dict, arr: dict) -> tuple[dict, dict | None, dict, list]:
    target_ids = _ids(oracle)
    endpoints = [Endpoint(*e) for e in meta["endpoints"]]
    poses = [oracle.pose(e) for e in endpoints]
    families = meta["families"]
    so = np.concatenate([[0], np.cumsum(arr["n_seg"])]).tolist()
    to = np.concatenate([[0], np.cumsum(arr["n_touch"])]).tolist()
    segs, touches = arr["segments"], arr["touches"].tolist()
    dur, length, cusps = arr["duration"].tolist(), arr["length"].tolist(), arr["cusps"].tolist()
    oi, di, fi = arr["origin"].tolist(), arr["dest"].tolist(), arr["family"].tolist()
    step = oracle.params.step
    words: dict[bytes, Word] = {}  # equal words share one sampling and one set of local hulls
    pieces: dict[tuple, frozenset] = {}
    transitions = {}
    empty = frozenset()
    gc_was = gc.isenabled()
    gc.disable()  # tens of thousands of small objects, none of them garbage
    try:
        for k in range(len(dur)):
            rows = segs[so[k]:so[k + 1]]
            key = rows.tobytes()
            word = words.get(key)
            if word is None:
                word = words[key] = Word(model, step, rows)
            tk = tuple(touches[to[k]:to[k + 1]])
            hit = pieces.get(tk)
            if hit is None:
                hit = pieces[tk] = frozenset(target_ids[i] for i in tk)
            a, b = oi[k], di[k]
            transitions[(endpoints[a], endpoints[b])] = LazyTransition.placed(
                endpoints[a], endpoints[b], dur[k], length[k], cusps[k], Placed(word, poses[a], poses[b]), hit,
                empty, families[fi[k]])
    finally:
        if gc_was:
            gc.enable()
    dwell = None
    if "n_dwell" in arr:
        do = np.concatenate([[0], np.cumsum(arr["n_dwell"])])
        dwell = {Endpoint(*e): frozenset(target_ids[i] for i in arr["dwell"][do[k]:do[k + 1]])
                 for k, e in enumerate(meta["dwell"])}
    none = [(endpoints[a], endpoints[b]) for a, b in meta.get("none", [])]
    return transitions, dwell, meta["stats"], none


def _ids(oracle) -> list[str]:
    return [t.id for t in oracle.instance.targets]


def save_hole_part(oracle, model: RigModel, part: dict) -> None:
    _save(part_file(oracle, model), part["transitions"], part["dwell"], part["stats"], _ids(oracle),
          part.get("none", ()))


def load_hole_part(oracle, model: RigModel) -> dict | None:
    got = _load(oracle, model, part_file(oracle, model))
    if got is None or got[1] is None:
        return None
    return {"transitions": got[0], "dwell": got[1], "stats": got[2], "none": got[3]}


def save_rig_part(oracle, rig_id: str, part: dict) -> None:
    _save(part_file(oracle, oracle.model_of(rig_id), rig_id), part["transitions"], None, part["stats"],
          _ids(oracle))


def load_rig_part(oracle, rig_id: str) -> dict | None:
    model = oracle.model_of(rig_id)
    got = _load(oracle, model, part_file(oracle, model, rig_id))
    if got is None:
        return None
    return {"transitions": got[0], "stats": got[2]}
