"""Transitions that keep only their word: a candidate word placed at an origin pose, its samples, sweep
pieces and hulls derived when a caller first reads them (tables of tens of thousands of transitions hold a
few thousand sampled paths). Below the oracle and the cache (both use these types); above ``api``.

Durations in seconds, lengths in metres, headings in radians.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import shapely

from ..instance import Pose, RigModel
from .api import Endpoint, Transition
from . import path as pth
from .sweep import hulls as sweep_hulls, piece_bounds, piece_times

TWO_PI = 2.0 * math.pi


def wrap(a: float) -> float:
    """An angle (rad) wrapped to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


def to_world(local: np.ndarray, o: Pose, g: Pose) -> np.ndarray:
    """A path (N, 5) sampled in the origin's frame placed at origin ``o``, its last sample snapped to ``g``."""
    c, s = math.cos(o.heading), math.sin(o.heading)
    out = local.copy()
    out[:, 1] = o.x + c * local[:, 1] - s * local[:, 2]
    out[:, 2] = o.y + s * local[:, 1] + c * local[:, 2]
    out[:, 3] = o.heading + local[:, 3]
    out[-1, 1], out[-1, 2] = g.x, g.y
    out[-1, 3] = out[-1, 3] + wrap(g.heading - out[-1, 3])
    return out


class Word:
    """A candidate word of one rig model placed nowhere yet: its segments, and (computed when first
    needed, then kept) its sampling every ``step`` m in the origin's frame, its sweep pieces, their time
    windows and their convex hulls in that frame. Every transition made of the word shares it."""

    __slots__ = ("model", "step", "segments", "path", "bounds", "times", "hull_nverts", "hull_coords")

    def __init__(self, model: RigModel, step: float, segments, path: np.ndarray | None = None):
        self.model, self.step, self.path = model, step, path
        #: a tuple of :class:`~.path.Segment`, or (M, 3) rows gear, alpha (rad), length (m)
        self.segments = segments if isinstance(segments, np.ndarray) else tuple(segments)
        self.bounds = self.times = self.hull_nverts = self.hull_coords = None

    def segment_tuple(self) -> tuple[pth.Segment, ...]:
        """The word's segments as :class:`~.path.Segment` (rows read from a table file converted)."""
        segs = self.segments
        if isinstance(segs, np.ndarray):  # rows (gear, alpha, length) read from a table file
            return tuple(pth.Segment(int(g), float(a), float(ln)) for g, a, ln in segs)
        return segs

    def local_path(self) -> np.ndarray:
        """(N, 5) samples in the origin's frame (bit at (0, 0), heading 0; last sample the word's end)."""
        if self.path is None:
            self.path = pth.sample(self.segment_tuple(), self.model, self.step)[0]
        return self.path

    def pieces(self) -> tuple[list[tuple[int, int]], np.ndarray]:
        """Sweep pieces (sample index ranges) and their time windows (K, 2) in s."""
        if self.times is None:
            p = self.local_path()
            self.bounds = piece_bounds(p)
            self.times = piece_times(p, self.bounds)
        return self.bounds, self.times

    def local_hulls(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex counts (K,) and vertices (sum, 2) of the sweep hulls in the origin's frame."""
        if self.hull_coords is None:
            bounds, _ = self.pieces()
            hulls = sweep_hulls(self.local_path(), bounds, self.model)
            self.hull_nverts = shapely.get_num_coordinates(hulls)
            self.hull_coords = shapely.get_coordinates(hulls)
        return self.hull_nverts, self.hull_coords


@dataclass
class LocalPath:
    """A sampled candidate in the origin's frame, with what it reaches (used while planning)."""

    path: np.ndarray
    reach: float  #: m: every footprint lies within this distance of the origin
    origin_clear: bool  #: after the back-out the footprints keep off the origin pile
    word: Word | None  #: the candidate's word, sharing this sampling (None: rejected before sampling)
    used: bool = False  #: some transition was made of it


class Placed:
    """A word placed at an origin pose and ending exactly on the destination pose: derives a transition's
    ``path``, ``sweeps`` and ``sweep_times`` when they are first read (a table keeps only the words)."""

    __slots__ = ("word", "o", "g")

    def __init__(self, word: Word, o: Pose, g: Pose):
        self.word, self.o, self.g = word, o, g

    def derive(self, name: str):
        if name == "path":
            return to_world(self.word.local_path(), self.o, self.g)
        if name == "sweep_times":
            return self.word.pieces()[1]
        if name == "sweeps":
            nv, coords = self.ragged()
            ring = np.concatenate([[0], np.cumsum(nv)])
            return tuple(shapely.from_ragged_array(shapely.GeometryType.POLYGON, coords,
                                                   (ring, np.arange(len(nv) + 1))))
        raise AttributeError(name)

    def ragged(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex counts and world vertices of the sweep hulls (the local hulls rotated and moved)."""
        nv, local = self.word.local_hulls()
        c, s = math.cos(self.o.heading), math.sin(self.o.heading)
        return nv, local @ np.array([[c, s], [-s, c]]) + np.array([self.o.x, self.o.y])


class _Derived:
    """Data descriptor for a field of :class:`LazyTransition`: given a :class:`Placed` at construction,
    the value is derived from it on first read and then kept."""

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        d = obj.__dict__
        if self.name not in d:
            d[self.name] = d["_src"].derive(self.name)
        return d[self.name]

    def __set__(self, obj, value) -> None:
        if isinstance(value, Placed):
            obj.__dict__["_src"] = value
            obj.__dict__.pop(self.name, None)
        else:
            obj.__dict__[self.name] = tuple(value) if self.name == "sweeps" else value


class LazyTransition(Transition):
    """A :class:`Transition` whose ``path``, ``sweeps`` and ``sweep_times`` may be given as a
    :class:`Placed` word, derived from it when first read."""

    path = _Derived()
    sweeps = _Derived()
    sweep_times = _Derived()

    @classmethod
    def placed(cls, origin: Endpoint, dest: Endpoint, duration_s: float, length_m: float, cusps: int,
               src: Placed, touches: frozenset[str], avoided: frozenset[str], family: str) -> "LazyTransition":
        """A transition whose path, sweeps and sweep times derive from ``src`` (the fields set directly:
        tables make tens of thousands of these)."""
        tr = object.__new__(cls)
        tr.__dict__.update(origin=origin, dest=dest, duration_s=duration_s, length_m=length_m, cusps=cusps,
                           _src=src, touches=touches, avoided=avoided, family=family)
        return tr


def with_avoided(tr: Transition, avoided: frozenset[str]) -> Transition:
    """The transition with another ``avoided`` set (a lazy one stays lazy)."""
    src = tr.__dict__.get("_src")
    if src is None:
        return replace(tr, avoided=avoided)
    return LazyTransition.placed(tr.origin, tr.dest, tr.duration_s, tr.length_m, tr.cusps, src, tr.touches,
                                 avoided, tr.family)


def sweep_arrays(tr: Transition) -> tuple[np.ndarray, np.ndarray]:
    """Vertex counts (K,) and vertices (sum, 2) of a transition's sweep polygons, without building them
    when they are still lazy."""
    src = tr.__dict__.get("_src")
    if src is not None and "sweeps" not in tr.__dict__:
        return src.ragged()
    polys = np.array(tr.sweeps, dtype=object)
    return shapely.get_num_coordinates(polys), shapely.get_coordinates(polys)

