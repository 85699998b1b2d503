"""Contiguous runs of a hole order for the rigs: h_alloc^val of Mansouri et al. 2016, shared.

The value ordering of the search's machine-allocation sub-problem
(:mod:`dp3_cp.search.allocation`) and the constructive start of the CP planner
(:mod:`dp3_cp.cp.serpentine`) both use it; it lives outside both packages so
that neither imports the other.

A value of the allocation variable is a complete assignment of rigs to the
totally ordered holes. The heuristic proposes, best first, assignments where
(1) each rig drills one contiguous run of the order, (2) the runs start and
end on holes next to an open area, and (3) the work is evenly shared, in this
order of priority (closed run ends counted per run), except that splits using
every rig come first (an idle rig still drives from its start to its park pose,
across the ways in and out of the others: on the bundled benches its start
footprint then blocks a working rig and coordination finds no order), and
splits more unbalanced than :data:`MAX_IMBALANCE` come after the others unless
they cut the order where it passes through an open area (the last hole of a
run and the first of the next both open: the rigs meet where they do not block
each other) and stay within twice that limit (bench53's 4 rows for 3 rigs
split as 1 row / 1 row / 2 rows, imbalance 0.74, the only split found to plan;
the limit keeps out splits that get open ends from a run of one hole). Runs go
to rigs by the permutation with the shortest straight-line distance from each
rig's start pose to its first hole and from its last hole to its park pose;
permutations that give a rig a hole it must not drill are skipped.

These are pure functions of the order, the weights and the open holes (ids,
metres, seconds); the planners call them, the tests call them directly.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Callable, Iterator, Mapping, Sequence


MAX_IMBALANCE = 0.5  #: splits whose (largest - smallest) / mean run work exceeds this are tried late
#: cut combinations enumerated at most per split count (past it, each cut keeps the positions nearest its
#: balanced position: 213 holes for 5 rigs enumerated 1.6 M combinations, 4 s, where no deadline can stop it)
MAX_SPLITS = 10_000


@dataclass(frozen=True)
class Allocation:
    """Rig id -> its run of holes (in drilling order); the ranking keys that put it where it is."""

    runs: Mapping[str, tuple[str, ...]]
    imbalance: float  #: (largest run work - smallest) / mean run work
    closed_ends: int  #: run ends (first or last hole) not next to an open area
    distance_m: float  #: start-to-first plus last-to-park distances, summed over rigs

    def rig_of(self) -> dict[str, str]:
        """Hole id -> rig id."""
        return {h: r for r, run in self.runs.items() for h in run}


def contiguous_splits(order: Sequence[str], n_runs: int, weights: Mapping[str, float] | None = None,
                      open_set: frozenset[str] | set[str] = frozenset(), window: int | None = None,
                      required: frozenset[int] | set[int] = frozenset()
                      ) -> list[tuple[tuple[tuple[str, ...], ...], float, int]]:
    """Splits of ``order`` into ``n_runs`` non-empty contiguous runs, best first.

    Each item is (runs, imbalance, closed ends). Only cuts within ``window`` holes of
    the evenly balanced cut positions are tried (default: a third of a mean run, at least 2),
    and the open cuts (:func:`open_cuts`) anywhere, unless that makes more than :data:`MAX_SPLITS`
    combinations: then each cut keeps only a few positions, the open cuts within the window nearest its
    balanced position first, then the other positions nearest it. Every cut
    position in ``required`` (a run boundary before ``order[c]``) is one of the cuts of every split.
    Ranked by (closed ends, imbalance rounded to 5 %, imbalance).
    """
    n = len(order)
    k = max(1, min(n_runs, n))
    if n == 0:
        return [((), 0.0, 0)]
    w = [float(weights[h]) if weights is not None else 1.0 for h in order]
    cum = list(itertools.accumulate(w))
    total = cum[-1]
    if window is None:
        window = max(2, n // (3 * k))
    ideal = []
    for j in range(1, k):  # cut j: the first index of run j, where the work passes j/k of the total
        target = total * j / k
        ideal.append(min(range(1, n), key=lambda c: abs(cum[c - 1] - target)) if n > 1 else 1)
    required = set(required)
    if len(required) > k - 1:
        return []
    extra = open_cuts(order, open_set) | required
    ranges = [sorted(set(range(max(1, c - window), min(n - 1, c + window) + 1)) | extra) for c in ideal]
    if math.prod(len(r) for r in ranges) > MAX_SPLITS:  # many rigs on a long order: the open cuts within the
        # window nearest the ideal, then the other cuts nearest it (the ranking prefers open run ends)
        keep = max(3, int(MAX_SPLITS ** (1.0 / len(ranges))))
        ranges = [sorted(set(sorted(r, key=lambda x: (not (x in extra and abs(x - c) <= window), abs(x - c), x))
                             [:keep]) | required)
                  for r, c in zip(ranges, ideal)]
    out = []
    for cuts in itertools.product(*ranges):
        if any(b <= a for a, b in zip(cuts, cuts[1:])) or not required.issubset(cuts):
            continue
        bounds = (0, *cuts, n)
        runs = tuple(tuple(order[a:b]) for a, b in zip(bounds, bounds[1:]))
        if any(not r for r in runs):
            continue
        work = [sum(w[a:b]) for a, b in zip(bounds, bounds[1:])]
        mean = total / k
        imbalance = (max(work) - min(work)) / mean if mean > 0 else 0.0
        closed = sum((r[0] not in open_set) + (r[-1] not in open_set) for r in runs)
        out.append((runs, imbalance, closed))
    out.sort(key=lambda s: (s[2], round(s[1] / 0.05), s[1]))
    return out


def open_cuts(order: Sequence[str], open_set: frozenset[str] | set[str]) -> set[int]:
    """Cut positions c (run boundaries before ``order[c]``) where ``order[c - 1]`` and ``order[c]``
    are both next to an open area: the order leaves the pattern there and enters it again."""
    return {c for c in range(1, len(order)) if order[c - 1] in open_set and order[c] in open_set}


def allocations(order: Sequence[str], rigs: Sequence[str], *,
                weights: Mapping[str, float] | None = None,
                open_set: frozenset[str] | set[str] = frozenset(),
                distance: Callable[[str, str, str], float] | None = None,
                may_drill: Callable[[str, str], bool] | None = None,
                per_split: int = 2, window: int | None = None,
                required: frozenset[int] | set[int] = frozenset(),
                may_take: Callable[[str, tuple[str, ...]], bool] | None = None) -> Iterator[Allocation]:
    """Complete assignments of ``rigs`` to the holes of ``order``, best first (see module docstring).

    ``distance(rig, first, last)``: metres from the rig's start to ``first`` plus from ``last``
    to its park pose; ``may_drill(rig, hole)``: the forbid rules. At most ``per_split``
    rig permutations are proposed per split. Rigs left without a run (fewer holes than
    rigs, or a split into fewer runs) get empty runs. ``required``: cut positions every split
    has (see :func:`contiguous_splits`). ``may_take(rig, run)``: False when the rig cannot drill that
    run whatever else is decided (asked lazily, the nearest permutations first).
    """
    k_max = max(1, min(len(rigs), len(order)))
    splits = []
    for k in range(k_max, 0, -1):  # every rig first; fewer rigs when that gives open run ends
        splits += [(closed, k_max - k, imbalance, runs)
                   for runs, imbalance, closed in contiguous_splits(order, k, weights, open_set, window, required)]
    # every rig first (rigs left idle must still drive from their start to their park pose, across
    # the others' ways in and out), then splits within MAX_IMBALANCE (twice that with an open
    # cut), then closed ends per run, then balance
    def late(imbalance: float, runs: tuple[tuple[str, ...], ...]) -> bool:
        cut_open = any(a[-1] in open_set and b[0] in open_set for a, b in zip(runs, runs[1:]))
        return imbalance > (2.0 if cut_open else 1.0) * MAX_IMBALANCE

    splits.sort(key=lambda s: (s[1], late(s[2], s[3]), round(s[0] / max(1, len(s[3])), 6),
                               round(s[2] / 0.05), s[2]))
    for closed, _, imbalance, runs in splits:
        options = []
        for perm in itertools.permutations(rigs, len(runs)):
            if may_drill is not None and any(not may_drill(r, h) for r, run in zip(perm, runs) for h in run):
                continue
            d = sum(distance(r, run[0], run[-1]) for r, run in zip(perm, runs)) if distance else 0.0
            options.append((d, perm))
        options.sort(key=lambda o: o[0])
        taken = 0
        for d, perm in options:
            if taken >= per_split:
                break
            if may_take is not None and not all(may_take(r, run) for r, run in zip(perm, runs)):
                continue
            taken += 1
            assigned = dict(zip(perm, runs))
            full = {r: assigned.get(r, ()) for r in rigs}
            yield Allocation(full, imbalance, closed, d)


def euclid(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Straight-line distance (m)."""
    return math.hypot(a[0] - b[0], a[1] - b[1])
