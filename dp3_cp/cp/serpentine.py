"""A serpentine constructive solution (the paper's Figure 10), as an early plan and a CP-SAT hint.

Rows come from :func:`dp3_cp.topology.instance_rows`, in their order across
the bench. Each row is oriented from its *open end* (the end nearer the rigs'
start and park poses) to its *tight end*. The rows are cut into one contiguous
block per rig (every split is tried: first balanced by work, then with an
even number of rows per block), and blocks go to rigs by the permutation with
the shortest straight-line start and park legs. Within a block the rig drills
row after row in alternating directions so that its last row runs from the
tight end to the open end: it ends next to its park pose, and its park leg
need not cross piles (a block with an odd number of rows starts by driving
out along its undrilled first row). Benches of more than ``LARGE_HOLES`` holes
(and any bench when asked, ``candidates(instance, large=True)``: the first plan's
quick turn) get *reverse-out* runs (:func:`_reverse_out`): balanced runs in which every
row piece is entered from the open end and drilled backing out towards it, so
that no rig turns at the tight end, and the same blocks of whole rows drilled
towards each rig's own side (:func:`_own_side_blocks`: every row entered from
its end nearer that rig's start and park poses and drilled backing out towards
it; before the reverse-out runs when rigs start at both ends of the rows, so
that each works from its own); :func:`timed_construction` routes a
candidate around each rig's own piles and times it without CP-SAT
(:mod:`.timing`), re-routing where piles close a cycle.

Headings: a depth-first search per rig over the grid headings of each hole,
preferring headings along the row pointing back at the drilled holes (which way
the rig moves along the row read off the positions: :func:`_sense_of`; the rig
backs into undrilled ground), then the other along-row heading, then the rest;
a step is allowed when a motion from the previous endpoint touches none of the
piles the rig has drilled so far nor any pile of the other rigs' blocks (so the
plan holds whenever those are drilled), or when that fails, none of the other
rigs' piles that may exist by then (their no-wait drill ends, less a margin;
the rigs are routed twice so each sees the others' routed times); the
tables' options are tried first, then the oracle is asked around those piles;
the park leg must avoid every other pile. Search
is written by hand: it is a tiny backtracking over at most 8 values per hole,
which no library in the stack provides directly.

Units: metres, seconds; headings are grid indices.
"""
from __future__ import annotations

import itertools
import math
import time
from typing import Mapping

import numpy as np

from ..instance import Instance
from ..motion.api import MotionOracle
from ..motion.oracle import OracleParams
from ..topology import cross_rows, instance_rows, row_gap
from .arcs import Arcs, Option
from .coordinate import Construction, coordinate
from .headings import Steps, route_headings

Serpentine = Construction  #: a constructive solution of this module

MAX_SPLITS = 20_000  #: row splits scored at most (cut positions enumerated in order)
BLOCK_IMBALANCE = 0.3  #: row blocks with a larger (max - min) / mean hole count are tried late
LATE_BLOCKS = 2  #: ... after this many allocations of the serpentine order
LARGE_HOLES = 150  #: benches with more holes get balanced serpentine runs instead of the search's allocations
POOL_SHARE = 0.25  #: share of the time to the deadline that gathering candidates may take


def _oriented_rows(instance: Instance, across: bool = False) -> tuple[list[list[str]], float] | None:
    """Rows across the bench, each from its open end to its tight end, and the direction (rad) from
    the open to the tight end (along which :func:`_preferred` reads "pointing back"); ``across``: the
    lines across the rows instead (:func:`dp3_cp.topology.cross_rows`)."""
    if len(instance.targets) < 2:
        return None
    _, rows = instance_rows(instance)
    pos = {t.id: (t.x, t.y) for t in instance.targets}
    lines, theta = rows.rows, rows.direction
    if across:
        lines = cross_rows({h: np.array(p) for h, p in pos.items()}, rows)
        theta = rows.direction + math.pi / 2
    cx = sum(p.x for r in instance.rigs for p in (r.start, r.park)) / (2 * len(instance.rigs))
    cy = sum(p.y for r in instance.rigs for p in (r.start, r.park)) / (2 * len(instance.rigs))
    out = []
    along = 0.0  # open -> tight displacement projected on the lines' direction (m)
    ux, uy = math.cos(theta), math.sin(theta)
    for row in lines:
        row = list(row)
        a, b = pos[row[0]], pos[row[-1]]
        if math.hypot(b[0] - cx, b[1] - cy) < math.hypot(a[0] - cx, a[1] - cy):
            row.reverse()
            a, b = b, a
        along += (b[0] - a[0]) * ux + (b[1] - a[1]) * uy
        out.append(row)
    # the topology's direction points away from the fence; here it must point open -> tight end
    return out, theta if along >= 0.0 else theta + math.pi


def _row_sets(instance: Instance) -> list[tuple[list[list[str]], float]]:
    """The row sets the constructions run along, in order: the oriented rows (:func:`_oriented_rows`);
    on a tight pattern, where a rig standing on a row with both its neighbour rows drilled would touch
    their piles (row gap under the rig's width plus twice the pile radius and the oracle's default
    margin), and the lines across the rows lie farther apart, those lines first. On such a bench a rig driving
    along a row sweeps over the neighbour rows' piles whenever a collar off the line makes it steer
    (12 m rigs on a surveyed 3.6 x 3 m grid); along the lines across it has room to."""
    got = _oriented_rows(instance)
    if got is None:
        return []
    pos = {t.id: np.array((t.x, t.y)) for t in instance.targets}
    models = [instance.model_of(r.id) for r in instance.rigs]
    margin = OracleParams().margin
    reach = max(m.width + 2.0 * (m.pile_radius + margin) for m in models)
    gap = row_gap(pos, got[0], got[1])
    if gap >= reach:
        return [got]
    across = _oriented_rows(instance, across=True)
    if across is None or len(across[0]) in (1, len(instance.targets)) or row_gap(pos, *across) <= gap:
        return [got]
    return [across, got]


def _rows_of(sets: list[tuple[list[list[str]], float]], cand: Mapping[str, list[str]]) -> int | None:
    """The index in ``sets`` (:func:`_row_sets`) of the row set a candidate runs along: the one holding the
    most of its consecutive holes in one row (the last, the topology's rows, on a tie); None with no sets."""
    def along(rows: list[list[str]]) -> int:
        row_of = {h: k for k, row in enumerate(rows) for h in row}
        return sum(row_of[a] == row_of[b] for seq in cand.values() for a, b in zip(seq, seq[1:]))
    return max(reversed(range(len(sets))), key=lambda k: along(sets[k][0]), default=None)


def _split_rows(instance: Instance, rows: list[list[str]], m: int) -> list[list[list[str]]]:
    """Contiguous blocks of rows, one per rig (fewer when there are fewer rows): least
    imbalance of drilling work (to 5 %), then fewest blocks with an odd number of rows."""
    model = instance.model_of(instance.rigs[0].id)
    work = [sum(instance.drill_time(h, model) + model.level_s + model.delevel_s for h in row) for row in rows]
    n = len(rows)
    k = max(1, min(m, n))
    total = sum(work)
    best, best_key = None, None
    for cuts in itertools.islice(itertools.combinations(range(1, n), k - 1), MAX_SPLITS):
        bounds = (0, *cuts, n)
        w = [sum(work[a:b]) for a, b in zip(bounds, bounds[1:])]
        odd = sum((b - a) % 2 for a, b in zip(bounds, bounds[1:]))
        imb = (max(w) - min(w)) / (total / k) if total > 0 else 0.0
        key = (round(imb / 0.05), odd, imb)
        if best_key is None or key < best_key:
            best, best_key = bounds, key
    return [rows[a:b] for a, b in zip(best, best[1:])]


def _block_sequence(block: list[list[str]]) -> tuple[list[str], list[int]]:
    """Holes of a block in drilling order and, per hole, +1 when drilled open -> tight end."""
    seq, sense = [], []
    k = len(block)
    for j, row in enumerate(block):
        outward = (k - 1 - j) % 2 == 1  # the last row comes back towards the open end
        holes = row if outward else row[::-1]
        seq += holes
        sense += [1 if outward else -1] * len(holes)
    return seq, sense


def _assign(instance: Instance, blocks: list[list[list[str]]], route=None) -> dict[str, list[list[str]]]:
    """Blocks to rigs: the permutation with the shortest start and park legs (forbid rules kept);
    ``route(rig, block)``: the block's holes in that rig's drilling order (default: its serpentine)."""
    rigs = [r.id for r in instance.rigs]
    pos = {t.id: (t.x, t.y) for t in instance.targets}
    route = route or (lambda r, block: _block_sequence(block)[0])
    cost = {}
    for r in rigs:
        rg = instance.rig(r)
        for k, block in enumerate(blocks):
            seq = route(r, block)
            a, b = pos[seq[0]], pos[seq[-1]]
            bad = sum(not instance.may_drill(r, h) for h in seq)
            cost[r, k] = bad * 1e6 + math.hypot(a[0] - rg.start.x, a[1] - rg.start.y) \
                + math.hypot(b[0] - rg.park.x, b[1] - rg.park.y)
    perms = itertools.permutations(rigs, len(blocks)) if len(rigs) <= 6 else [tuple(rigs[:len(blocks)])]
    best = min(perms, key=lambda perm: sum(cost[r, k] for k, r in enumerate(perm)))
    out = {r: [] for r in rigs}
    for r, blk in zip(best, blocks):
        out[r] = blk
    return out


def _own_side_blocks(instance: Instance, blocks: list[list[list[str]]]) -> dict[str, list[str]]:
    """Rig id -> holes in drilling order: blocks of whole rows (:func:`_split_rows`), each drilled
    by :func:`_own_side` (no rig turns at a row's far end, and where rigs start at either end of the
    rows each works from its own), blocks to rigs by the shortest start and park legs."""
    own = _assign(instance, blocks, route=lambda r, b: _own_side(instance, r, b))
    return {r: _own_side(instance, r, b) if b else [] for r, b in own.items()}


def _both_ends(instance: Instance, rows: list[list[str]]) -> bool:
    """Whether some rigs start and park beyond one end of the rows and others beyond the other end
    (the midpoint of a rig's start and park, measured along the longest row from the holes'
    centroid, more than half that row's length away on either side)."""
    pos = {t.id: (t.x, t.y) for t in instance.targets}
    row = max(rows, key=lambda r: math.dist(pos[r[0]], pos[r[-1]]))
    half = math.dist(pos[row[0]], pos[row[-1]]) / 2.0
    if half <= 0.0:
        return False
    ux, uy = ((pos[row[-1]][i] - pos[row[0]][i]) / (2.0 * half) for i in (0, 1))
    cx, cy = (sum(p[i] for p in pos.values()) / len(pos) for i in (0, 1))
    along = [((r.start.x + r.park.x) / 2 - cx) * ux + ((r.start.y + r.park.y) / 2 - cy) * uy for r in instance.rigs]
    return any(a > half for a in along) and any(a < -half for a in along)


def _own_side(instance: Instance, rig: str, block: list[list[str]]) -> list[str]:
    """A block of whole rows drilled reverse-out towards ``rig``'s own side: each row entered from
    its end nearer the rig's start and park poses, driven through to its far end and drilled backing
    out towards the near end; the rows taken across the block in the sense that gives the shorter
    start and park legs (m)."""
    pos = {t.id: (t.x, t.y) for t in instance.targets}
    rg = instance.rig(rig)
    ends = ((rg.start.x, rg.start.y), (rg.park.x, rg.park.y))

    def near(h: str) -> float:
        return sum(math.dist(pos[h], e) for e in ends)

    rows = [list(row) if near(row[0]) > near(row[-1]) else list(row[::-1]) for row in block]  # far end first
    ways = [[h for row in order for h in row] for order in (rows, rows[::-1])]
    return min(ways, key=lambda seq: math.dist(ends[0], pos[seq[0]]) + math.dist(pos[seq[-1]], ends[1]))


def _preferred(instance: Instance, heads: tuple[int, ...], direction: float, sense: int) -> list[int]:
    """Grid headings ordered: pointing back along the row at the drilled holes, the other along-row
    heading, then by angle to the row axis."""
    grid = instance.settings.heading_grid_deg()
    back = math.degrees(direction) + (180.0 if sense > 0 else 0.0)

    def key(k: int) -> tuple[float, float]:
        d = abs((grid[k] - back + 180.0) % 360.0 - 180.0)
        return (min(d, 180.0 - d), d)
    return sorted(heads, key=key)


def _drill_ends(instance: Instance, rig: str, seq: list[str], options: list[Option] | None) -> dict[str, float]:
    """Drill end (s) of each hole of a rig that never waits: with its options' durations, or with
    dwell times only (no motion time: the earliest the piles can exist) when ``options`` is None."""
    model = instance.model_of(rig)
    out, t = {}, 0.0
    for k, h in enumerate(seq):
        t += options[k].transition.duration_s if options is not None else 0.0
        t += model.level_s + instance.drill_time(h, model)
        out[h] = t
        t += model.delevel_s
    return out


def _sense_of(instance: Instance, rows: list[list[str]], seq: list[str], direction: float) -> list[int]:
    """Per hole of ``seq``: +1 when the rig moves along ``direction`` (open -> tight end) there, -1
    otherwise, read off the positions of the next hole of the same row (or the previous one for a
    row's last hole), so that it holds whichever end of the row a rig works from."""
    row_of = {h: k for k, row in enumerate(rows) for h in row}
    pos = {t.id: (t.x, t.y) for t in instance.targets}
    ux, uy = math.cos(direction), math.sin(direction)

    def along(a: str, b: str) -> int:
        return 1 if (pos[b][0] - pos[a][0]) * ux + (pos[b][1] - pos[a][1]) * uy > 0.0 else -1
    out = []
    for j, h in enumerate(seq):
        if j + 1 < len(seq) and row_of[seq[j + 1]] == row_of[h]:
            out.append(along(h, seq[j + 1]))
        elif j > 0 and row_of[seq[j - 1]] == row_of[h]:
            out.append(along(seq[j - 1], h))
        else:
            out.append(-1)
    return out


def _candidates(instance: Instance, rows: list[list[str]], large: bool | None = None):
    """Rig id -> holes in drilling order, best first: the row blocks (when there are at least as
    many rows as rigs; on ``large`` benches, by default those of more than ``LARGE_HOLES`` holes, also
    drilled towards each rig's own side, :func:`_own_side_blocks`: next when the rigs start at both
    ends of the rows, else after the reverse-out runs), then the allocations of
    :func:`dp3_cp.runs.allocations` over the serpentine of the rows (contiguous runs, open run ends
    first; on large benches one balanced split, :func:`_balanced_runs`), each run driven in the
    direction that ends it nearer the open end."""
    from ..runs import allocations
    from ..topology import instance_rows as _rows, open_holes

    rigs = [r.id for r in instance.rigs]
    large = len(instance.targets) > LARGE_HOLES if large is None else large
    late = None
    split = _split_rows(instance, rows, len(rigs)) if len(rows) >= len(rigs) else None
    if split is not None:
        blocks = _assign(instance, split)
        by_rows = {r: _block_sequence(b)[0] if b else [] for r, b in blocks.items()}
        sizes = [len(v) for v in by_rows.values()]
        if (max(sizes) - min(sizes)) / (sum(sizes) / len(sizes)) <= BLOCK_IMBALANCE:
            yield by_rows
        else:
            late = by_rows
    order = [h for j, row in enumerate(rows) for h in (row if j % 2 == 0 else row[::-1])]
    pos = {t.id: (t.x, t.y) for t in instance.targets}
    depth = {h: i / max(1, len(row) - 1) for row in rows for i, h in enumerate(row)}
    model = instance.model_of(rigs[0])
    weights = {t.id: instance.drill_time(t.id, model) + model.level_s + model.delevel_s for t in instance.targets}
    graph, _ = _rows(instance)
    open_set = open_holes(graph, instance.geofence_polygon(), model.length)

    def distance(r: str, first: str, last: str) -> float:
        rg = instance.rig(r)
        return (math.hypot(pos[first][0] - rg.start.x, pos[first][1] - rg.start.y)
                + math.hypot(pos[last][0] - rg.park.x, pos[last][1] - rg.park.y))

    def driven(runs: dict[str, list[str]]) -> dict[str, list[str]]:
        return {r: (run[::-1] if run and depth[run[0]] < depth[run[-1]] else list(run)) for r, run in runs.items()}

    if large:  # enumerating every split (the search's allocations) takes minutes
        own = _own_side_blocks(instance, split) if split is not None else None
        first = own is not None and _both_ends(instance, rows)  # each rig works from its own end
        if first:
            yield own
        for across in (rows[::-1], rows):  # the runs' shared rows either way round
            yield _reverse_out(instance, across, rigs, weights, distance)
        if own is not None and not first:
            yield own
        if late is not None:  # whole rows end at the open end, next to the park poses
            yield late
        yield driven(_balanced_runs(instance, order, rigs, weights, distance))
        return
    for k, alloc in enumerate(allocations(order, rigs, weights=weights, open_set=open_set, distance=distance,
                                          may_drill=instance.may_drill)):
        if k == LATE_BLOCKS and late is not None:
            yield late
        yield driven(alloc.runs)


def _reverse_out(instance: Instance, rows: list[list[str]], rigs: list[str], weights: Mapping[str, float],
                 distance) -> dict[str, list[str]]:
    """Rows without turns at the tight end: the rows (in the order given, each from its open end) cut
    into balanced contiguous runs (:func:`_balanced_runs`), and every row piece of a run drilled from its tight-end
    hole back to the open end (the rig drives in over the piece's undrilled holes, then backs from
    hole to hole towards the open end, its piles ahead of it). A run's first piece is the tight part
    of a row it shares with the run before, driven through first, at the start; its last piece the
    open part of the row it shares with the run after, drilled last: so the neighbour's drive
    through comes before those holes are drilled, and every rig ends at the open end. Costs one
    drive along a row per piece; spares the tight-end turns that sweep over the neighbours' rows."""
    row_of = {h: k for k, row in enumerate(rows) for h in row}
    runs = _balanced_runs(instance, [h for row in rows for h in row], rigs, weights, distance)
    return {r: [h for _, piece in itertools.groupby(run, key=row_of.__getitem__) for h in list(piece)[::-1]]
            for r, run in runs.items()}


def _balanced_runs(instance: Instance, order: list[str], rigs: list[str], weights: Mapping[str, float],
                   distance) -> dict[str, list[str]]:
    """``order`` cut into one contiguous run per rig of near-equal work (s), runs given to rigs by
    the permutation with the shortest straight start and park legs (``distance(rig, first, last)``,
    m; every permutation up to 6 rigs, else in order; the forbid rules kept when they can be)."""
    total = sum(weights[h] for h in order)
    runs, cur, acc = [], [], 0.0
    for h in order:
        cur.append(h)
        acc += weights[h]
        if acc >= total * (len(runs) + 1) / len(rigs) - 1e-9 and len(runs) < len(rigs) - 1:
            runs.append(cur)
            cur = []
    runs.append(cur)
    perms = itertools.permutations(rigs, len(runs)) if len(rigs) <= 6 else [tuple(rigs[:len(runs)])]
    best = min(perms, key=lambda perm: (
        sum(not instance.may_drill(r, h) for r, run in zip(perm, runs) for h in run),
        sum(min(distance(r, run[0], run[-1]), distance(r, run[-1], run[0])) for r, run in zip(perm, runs) if run)))
    out = {r: [] for r in rigs}
    out.update({r: run for r, run in zip(best, runs)})
    return out


def serpentines(instance: Instance, oracle: MotionOracle, arcs: Arcs, limit: int = 6,
                deadline: float | None = None):
    """Complete constructive solutions (see module docstring), best first, at most ``limit``
    candidates tried, each with the headings preferred facing back at the drilled holes, then facing
    the undrilled ones (the rig then turns more, but its start legs differ); nothing more once
    ``time.monotonic()`` passes ``deadline``.

    Each rig's holes come from :func:`_candidates`; a candidate is skipped when the heading search
    finds no motions for some rig (or leaves a hole to no rig)."""
    sets = _row_sets(instance)
    steps = Steps(arcs, oracle)
    everything = {t.id for t in instance.targets}
    from .model import _same_pose

    def idle_ok(r: str) -> bool:
        rg = instance.rig(r)
        return arcs.direct[r] is not None or _same_pose(rg.start, rg.park)

    def work(cand: dict[str, list[str]]) -> float:  # the largest nominal dwell of one rig (s)
        return max(sum(instance.drill_time(h, instance.model_of(r)) for h in seq) for r, seq in cand.items())

    pool = []
    now = time.monotonic()
    gather_until = None if deadline is None else now + POOL_SHARE * max(0.0, deadline - now)
    for cand, got in itertools.islice(_in_turn(instance, sets), 20 * limit * len(sets)):
        if gather_until is not None and time.monotonic() > gather_until and pool:
            break  # the search's allocations are slow to enumerate on large benches
        if any(cand == c for c, _ in pool) or any(not seq and not idle_ok(r) for r, seq in cand.items()):
            continue
        if set().union(*cand.values()) != everything or any(
                not instance.may_drill(r, h) for r, seq in cand.items() for h in seq):
            continue
        pool.append((cand, got))
    lo = min((work(c) for c, _ in pool), default=0.0)
    pool.sort(key=lambda item: round((work(item[0]) - lo) / max(1.0, 0.05 * lo)))  # balanced first, stable
    seen: set = set()
    for (cand, (rows, direction)), flip in itertools.product(pool[:limit], (0.0, math.pi)):
        facing = direction + flip
        if deadline is not None and time.monotonic() > deadline:
            return
        opts, parks, ok = {}, {}, True
        ends = {r: _drill_ends(instance, r, seq, None) for r, seq in cand.items()}
        for _ in range(2):  # the second pass sees the other rigs' routed times
            for rig in instance.rigs:
                r = rig.id
                seq = cand[r]
                sense = _sense_of(instance, rows, seq, direction)
                heads = arcs.headings
                prefer = (lambda i, h, sense=sense: _preferred(instance, heads[h], facing, sense[i]))
                found = None
                for pile_time in ({h: 0.0 for q, e in ends.items() if q != r for h in e},
                                  {h: t for q, e in ends.items() if q != r for h, t in e.items()}):
                    found = route_headings(instance, steps, r, seq, prefer, pile_time, deadline)
                    if found is not None:
                        break
                if found is None:
                    ok = False
                    break
                opts[r], parks[r] = found
                ends[r] = _drill_ends(instance, r, seq, found[0])
            if not ok:
                break
        sig = tuple((r, tuple(o.name for o in opts[r]), parks[r] and parks[r].name) for r in cand) if ok else None
        if ok and sig not in seen:  # the facing variant often finds the very same motions
            seen.add(sig)
            yield Serpentine({r: list(cand[r]) for r in cand}, opts, parks, True)


def candidates(instance: Instance, large: bool | None = None):
    """Rig id -> holes in drilling order, best first (:func:`_candidates` over the oriented rows;
    ``large`` True: the large benches' row runs and blocks, whatever the bench's size)."""
    for cand, _ in _in_turn(instance, _row_sets(instance), large):
        yield cand


def _in_turn(instance: Instance, sets: list[tuple[list[list[str]], float]], large: bool | None = None):
    """``(candidate, (rows, direction))``: the candidates of each row set of ``sets`` (:func:`_row_sets`) in
    turn."""
    def tagged(got):
        for cand in _candidates(instance, got[0], large):
            yield cand, got
    streams = [tagged(got) for got in sets]
    while streams:
        for stream in list(streams):
            item = next(stream, None)
            if item is None:
                streams.remove(stream)
            else:
                yield item


def timed_construction(instance: Instance, oracle: MotionOracle, arcs: Arcs, space, cand: dict[str, list[str]],
                       deadline: float | None = None, log=None, dp: bool | None = None):
    """:func:`.coordinate.coordinate` for a candidate of this module: ``(Serpentine, Timed)`` or None.
    Headings by the depth-first search in the order of the preferences (along the rows pointing back
    at the drilled holes), and where that gives no timed routes (on long routes it runs out of its
    node budget), by the coordination's dynamic programme (exact for each rig's own piles, the
    preferences breaking ties; it takes the fastest park legs, which may cross each other's park
    poses); ``dp`` True or False: that one only. A candidate along the lines across the rows
    (:func:`_row_sets`) has its headings by the dynamic programme first: on a surveyed 3.6 x 3 m
    grid of 12 m rigs the depth-first search took 7-9 s per candidate and timed one of five, the
    programme 0.3-8 s and timed two, with a TTC 0.59x the search's."""
    sets = _row_sets(instance)
    k = _rows_of(sets, cand)
    if k is None:
        return None
    rows, direction = sets[k]
    order = (False, True) if k == len(sets) - 1 else (True, False)
    heads = arcs.headings
    senses = {r: _sense_of(instance, rows, seq, direction) for r, seq in cand.items()}
    prefer = {r: (lambda i, h, sense=senses[r]: _preferred(instance, heads[h], direction, sense[i])) for r in cand}
    for by_dp in (order if dp is None else (dp,)):
        if deadline is not None and time.monotonic() > deadline:
            break
        out = coordinate(instance, oracle, arcs, space, {r: list(seq) for r, seq in cand.items()}, prefer,
                         deadline=deadline, log=log, dp=by_dp)  # (the coordination may re-order a copy)
        if isinstance(out, tuple):
            return out
    return None
