"""The row direction of a drill pattern, for approach headings that fit it.

Holes of one row share their offset across the row. :func:`row_direction`
tries every direction from 0 to 180 degrees (``STEP_DEG`` apart), projects the
collars onto the direction's normal, bins the offsets (a quarter of the median
nearest-neighbour distance wide) and scores the direction by the sum of the
squared bin counts: the score is highest when whole rows fall into single bins.
This works for square, rectangular and staggered patterns alike (a nearest-
neighbour average does not: in a staggered pattern the diagonal neighbours
are as near as the ones along the row). The clarity of the answer is how far
the best score stands above the median one (``1 - median / best``: 0 no rows, near 1 clear rows). numpy
does the projections; the scoring is these few lines, so written here.

**Sub-patterns.** A bench may join patterns shot at different bearings.
:func:`sub_patterns` splits the holes into spatially separate groups
(scikit-learn's DBSCAN, a hole within ``GAP`` median hole distances of another
joins its group) and finds each group's row direction. The importer reports
the groups whose directions differ and, by this project's choice, sets the
heading grid by the largest group: one instance has one heading grid, and the
other groups' holes stay reachable on the 8 headings. To plan a sub-pattern
on its own grid, import it apart with ``--heading-offset``. Sub-patterns
that touch without a gap are read as one group (the dominant direction wins).

Angles: degrees counter-clockwise from east (x), as everywhere in dp3_cp;
:func:`compass` gives the mine's compass bearing (clockwise from north).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..topology import nearest_distances

STEP_DEG = 0.25  #: resolution of the direction search (degrees)
GAP = 2.5  #: sub-patterns are separated by gaps of more than this many median hole distances


@dataclass(frozen=True)
class SubPattern:
    """Holes (indices into the list given) whose rows run at ``direction_deg`` (CCW from east, [0, 180))."""

    holes: tuple[int, ...]
    direction_deg: float
    clarity: float


def compass(direction_deg: float) -> float:
    """A row direction (CCW from east) as a compass bearing in [0, 180) degrees; rows have two ends."""
    return round((90.0 - direction_deg) % 180.0, 1)


def _spacing(pts: np.ndarray) -> float:
    """Median nearest-neighbour distance (m)."""
    return float(np.median(nearest_distances(pts)))


def row_direction(xy: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """(row direction in [0, 180) degrees CCW from east, clarity 0..1); (0, 0) below 4 holes."""
    pts = np.asarray(xy, dtype=float)
    if len(pts) < 4:
        return 0.0, 0.0
    pts = pts - pts.mean(axis=0)
    width = max(_spacing(pts) / 4.0, 1e-3)
    angles = np.radians(np.arange(0.0, 180.0, STEP_DEG))
    normals = np.stack([-np.sin(angles), np.cos(angles)], axis=1)  # (A, 2)
    offsets = np.floor(normals @ pts.T / width).astype(np.int64)  # (A, N) bin of each hole
    offsets -= offsets.min(axis=1, keepdims=True)
    scores = np.array([np.square(np.bincount(row)).sum() for row in offsets], dtype=float)
    best = int(np.argmax(scores))
    clarity = 1.0 - float(np.median(scores)) / float(scores[best])
    return round(float(np.degrees(angles[best])), 3), round(float(max(clarity, 0.0)), 3)


def sub_patterns(xy: Sequence[tuple[float, float]], *, min_holes: int = 10) -> list[SubPattern]:
    """Spatially separate groups of at least ``min_holes`` holes with their row directions, largest first."""
    pts = np.asarray(xy, dtype=float)
    if len(pts) < max(4, min_holes):
        return []
    from sklearn.cluster import DBSCAN
    labels = DBSCAN(eps=GAP * _spacing(pts), min_samples=1).fit_predict(pts)
    out = []
    for lab in set(labels.tolist()):
        idx = np.flatnonzero(labels == lab)
        if len(idx) >= min_holes:
            direction, clarity = row_direction(pts[idx])
            out.append(SubPattern(tuple(int(i) for i in idx), direction, clarity))
    return sorted(out, key=lambda sp: -len(sp.holes))


def angle_apart(a: float, b: float, period: float = 180.0) -> float:
    """Difference of two directions modulo ``period`` degrees, in [0, period / 2]."""
    d = abs(a - b) % period
    return min(d, period - d)


def heading_offset(direction_deg: float, headings: int) -> float:
    """The grid offset (deg in [0, 360 / headings)) that puts approach headings along ``direction_deg``."""
    step = 360.0 / headings
    return round(direction_deg % step, 3)
