"""Words of motion segments (cubic spirals and straight lines, each in one gear),
their end poses, and their sampling into time-stamped paths.

A :class:`Segment` turns the heading by ``alpha`` (rad; 0 for a straight line)
over ``length`` metres of travel in ``gear`` (+1 forward, -1 reverse). In
reverse the bit moves against its heading: ``p' = gear * (cos h, sin h)``.
A word is a tuple of segments; a change of gear between two consecutive
segments is a cusp, where the rig stands still for the model's
``gear_change_s``.

Sampled paths follow FORMATS.md: an (N, 5) array of ``t`` (s), ``x``, ``y``
(m), ``heading`` (rad) and ``gear`` (for the stretch to the next sample), at
most ``step`` metres apart, times from the model's forward and reverse speeds,
each cusp held as two samples at one pose ``gear_change_s`` apart.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..instance import RigModel
from . import spiral

EPS_LEN = 1e-9  #: segments shorter than this (m) are dropped


@dataclass(frozen=True)
class Segment:
    """``length`` m of travel in ``gear`` (+1/-1) turning the heading by ``alpha`` rad (a cubic spiral)."""

    gear: int
    alpha: float
    length: float

    @property
    def is_line(self) -> bool:
        return self.alpha == 0.0


def clean(segments) -> tuple[Segment, ...]:
    """The word without empty segments."""
    return tuple(s for s in segments if s.length > EPS_LEN)


def end_pose(segments, x: float = 0.0, y: float = 0.0, h: float = 0.0) -> tuple[float, float, float]:
    """Pose (x, y, heading) reached by driving ``segments`` from ``(x, y, h)`` (exact quadrature)."""
    for seg in segments:
        if seg.length <= EPS_LEN:
            continue
        if seg.alpha == 0.0:
            ox, oy = seg.length, 0.0
        else:
            ex, ey = spiral.end_offset(seg.alpha, seg.length)
            ox, oy = float(ex), float(ey)
        c, s = math.cos(h), math.sin(h)
        x += seg.gear * (c * ox - s * oy)
        y += seg.gear * (s * ox + c * oy)
        h += seg.alpha
    return x, y, h


def cusps(segments) -> int:
    """Number of gear changes along a word."""
    return _cusps(clean(segments))


def _cusps(segs: tuple[Segment, ...]) -> int:
    return sum(1 for a, b in zip(segs, segs[1:]) if a.gear != b.gear)


def length(segments) -> float:
    """Travelled length (m) of a word."""
    return float(sum(s.length for s in segments))


def duration(segments, model: RigModel) -> float:
    """Time (s) to drive a word: lengths over the gear's speed plus ``gear_change_s`` per cusp."""
    segs = clean(segments)
    t = sum(s.length / (model.max_speed if s.gear > 0 else model.reverse_speed) for s in segs)
    return float(t + _cusps(segs) * model.gear_change_s)


#: what :func:`measure` has summed after some segments: driving time (s), length (m), cusps, last gear
Tally = tuple[float, float, int, "int | None"]
NO_TALLY: Tally = (0.0, 0.0, 0, None)


def tally(state: Tally, gear: int, lengths, model: RigModel) -> Tally:
    """``state`` after driving on in ``gear`` over the segments of ``lengths`` (m) that are not empty
    (the same sums, in the same order, as :func:`measure` over the clean word)."""
    t, length, cusps, prev = state
    for ln in lengths:
        if ln > EPS_LEN:
            t += ln / (model.max_speed if gear > 0 else model.reverse_speed)
            length += ln
            if prev is not None and prev != gear:
                cusps += 1
            prev = gear
    return t, length, cusps, prev


def tally_of(segs, model: RigModel) -> Tally:
    """The :data:`Tally` of a whole word (its empty segments skipped)."""
    state = NO_TALLY
    for sg in segs:
        state = tally(state, sg.gear, (sg.length,), model)
    return state


def measure(segs: tuple[Segment, ...], model: RigModel) -> tuple[float, float, int]:
    """:func:`duration` (s), :func:`length` (m) and :func:`cusps` of a clean word in one pass."""
    return measured(tally_of(segs, model), model)


def measured(state: Tally, model: RigModel) -> tuple[float, float, int]:
    """A tally's duration (s, gear changes included), length (m) and cusps."""
    t, length, cusps, _ = state
    return float(t + cusps * model.gear_change_s), float(length), cusps


@lru_cache(maxsize=4096)
def _spiral_points(alpha: float, length: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points of a spiral at ``n`` equal steps, from the origin at heading 0 (read-only arrays, cached:
    the turns of the planner's manoeuvre prefixes recur in thousands of candidates)."""
    out = spiral.sample_uniform(alpha, length, n)
    for a in out:
        a.flags.writeable = False
    return out


def sample(segments, model: RigModel, step: float = 0.25, start: tuple[float, float, float] = (0.0, 0.0, 0.0),
           goal: tuple[float, float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The time-stamped path (N, 5) of a word from ``start``, and the index of the segment of each sample.

    ``seg_of[i]`` is the segment that the stretch from sample ``i`` to ``i + 1`` belongs to
    (the first segment for the start sample). When ``goal`` is given the last sample is
    set to it exactly (it differs from the integrated end by far less than a millimetre).
    """
    segs = clean(segments)
    x0, y0, h0 = start
    xs, ys, hs, gs, ts, seg_of = [np.array([x0])], [np.array([y0])], [np.array([h0])], [], [np.array([0.0])], []
    t = 0.0
    prev_gear = segs[0].gear if segs else 1
    for k, seg in enumerate(segs):
        speed = model.max_speed if seg.gear > 0 else model.reverse_speed
        if seg.gear != prev_gear:  # cusp: stand still for the gear change
            t += model.gear_change_s
            xs.append(np.array([x0])), ys.append(np.array([y0])), hs.append(np.array([h0]))
            ts.append(np.array([t]))
            gs.append(np.array([prev_gear]))  # the arrival sample: a zero-length stretch, old gear
            seg_of.append(np.array([k - 1]))
        n = max(1, math.ceil(seg.length / step - 1e-9))
        s = seg.length * np.arange(1, n + 1) / n
        if seg.alpha == 0.0:
            ox, oy, dh = s, np.zeros_like(s), np.zeros_like(s)
        else:
            ox, oy, dh = _spiral_points(seg.alpha, seg.length, n)
        c, sn = math.cos(h0), math.sin(h0)
        px = x0 + seg.gear * (c * ox - sn * oy)
        py = y0 + seg.gear * (sn * ox + c * oy)
        ph = h0 + dh
        xs.append(px), ys.append(py), hs.append(ph)
        ts.append(t + s / speed)
        gs.append(np.full(n, seg.gear))  # gear of the stretches leaving the previous sample ... n-1
        seg_of.append(np.full(n, k))
        t = t + seg.length / speed
        x0, y0, h0 = float(px[-1]), float(py[-1]), float(ph[-1])
        prev_gear = seg.gear
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    h = np.concatenate(hs)
    tt = np.concatenate(ts)
    # gear column: gear of the stretch from each sample to the next; gs[j] lists the gears of the
    # stretches *arriving* at the samples appended at step j, i.e. leaving the sample before them.
    g_arr = np.concatenate(gs) if gs else np.zeros(0)
    gear = np.empty(len(x))
    gear[:-1] = g_arr
    gear[-1] = g_arr[-1] if len(g_arr) else 1.0
    so = np.concatenate(seg_of) if seg_of else np.zeros(0, int)
    seg_idx = np.empty(len(x), dtype=int)
    seg_idx[:-1] = so
    seg_idx[-1] = so[-1] if len(so) else 0
    if goal is not None:  # exact end; heading kept continuous along the array
        x[-1], y[-1] = goal[0], goal[1]
        h[-1] = h[-1] + ((goal[2] - h[-1] + math.pi) % (2 * math.pi) - math.pi)
    return np.column_stack([tt, x, y, h, gear]), seg_idx
