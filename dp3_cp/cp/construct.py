"""A constructive row-sweep solution, given to CP-SAT as a hint.

Rows come from :mod:`dp3_cp.topology` (K-means over neighbour-edge
directions). The sweep visits the rows one after another, each in
alternating direction (a serpentine, :func:`dp3_cp.topology.order_rows`), and is cut into contiguous blocks of
near-equal size, one per rig; the rig of each block, and the direction it
sweeps it in, are chosen to minimise the straight-line start and park legs
(all rig permutations for up to 6 rigs, else greedy). Holes forbidden to the
block's rig move to the nearest block whose rig may drill them. Headings:
greedily, the fastest option from the previous endpoint. The hint names model
variables (:mod:`.model`), so CP-SAT may repair whatever does not fit.
"""
from __future__ import annotations

import itertools
import math

from ..instance import Instance
from ..topology import instance_rows, order_rows
from .arcs import Arcs
from .model import PARK, START


def sweep_order(instance: Instance) -> list[str]:
    """Target ids in serpentine row order (rows from :func:`dp3_cp.topology.instance_rows`)."""
    if len(instance.targets) <= 2:
        return [t.id for t in instance.targets]
    _, rows = instance_rows(instance)
    return order_rows(rows)


def assign_blocks(instance: Instance, order: list[str]) -> dict[str, list[str]]:
    """Split the sweep into one contiguous block per rig (see module docstring)."""
    rigs = [r.id for r in instance.rigs]
    n, m = len(order), len(rigs)
    sizes = [n // m + (1 if k < n % m else 0) for k in range(m)]
    blocks, k = [], 0
    for s in sizes:
        blocks.append(order[k:k + s])
        k += s
    pos = {t.id: (t.x, t.y) for t in instance.targets}

    def cost(rig_id: str, block: list[str]) -> float:
        if not block:
            return 0.0
        rg = instance.rig(rig_id)
        a, b = pos[block[0]], pos[block[-1]]
        return math.hypot(a[0] - rg.start.x, a[1] - rg.start.y) + math.hypot(b[0] - rg.park.x, b[1] - rg.park.y)

    best, best_c = None, math.inf
    perms = itertools.permutations(range(m)) if m <= 6 else [tuple(range(m))]
    for perm in perms:
        c = 0.0
        for bi, ri in enumerate(perm):
            blk = blocks[bi]
            c += min(cost(rigs[ri], blk), cost(rigs[ri], blk[::-1]))
        if c < best_c:
            best, best_c = perm, c
    out: dict[str, list[str]] = {}
    for bi, ri in enumerate(best):
        blk = blocks[bi]
        r = rigs[ri]
        out[r] = blk if cost(r, blk) <= cost(r, blk[::-1]) else blk[::-1]
    for r in rigs:  # forbidden holes go to a rig that may drill them
        for tid in list(out[r]):
            if not instance.may_drill(r, tid):
                out[r].remove(tid)
                other = next((q for q in rigs if instance.may_drill(q, tid)), None)
                if other is not None:
                    out[other].append(tid)
    return out


def row_sweep_hint(instance: Instance, arcs: Arcs, blocks: dict[str, list[str]] | None = None) -> dict[str, int]:
    """Hint values by model variable name: arcs, skips, headings and the options along each block."""
    blocks = blocks if blocks is not None else assign_blocks(instance, sweep_order(instance))
    hint: dict[str, int] = {}
    for rig in instance.rigs:
        r = rig.id
        g = arcs.group_of[r]
        seq = blocks.get(r, [])
        for t in instance.targets:
            if instance.may_drill(r, t.id):
                hint[f"skip_{r}_{t.id}"] = 0 if t.id in seq else 1
        nodes = [START, *seq, PARK]
        head: int | None = None
        for a, b in zip(nodes[:-1], nodes[1:]):
            hint[f"x_{r}_{a}_{b}"] = 1
            if b == PARK:
                opts = arcs.park[r].get(a, []) if a != START else []
            elif a == START:
                opts = arcs.start[r].get(b, [])
            else:
                opts = arcs.hole[g].get((a, b), [])
            if a != START and head is not None:
                opts = [o for o in opts if o.origin.heading == head]
            if not opts:
                head = None
                continue
            o = min(opts, key=lambda o: (o.duration_u, len(o.touches)))
            scope = g if (a != START and b != PARK) else r
            hint[f"o_{scope}_{o.name}"] = 1
            if b != PARK:
                head = o.dest.heading
                hint[f"h_{b}_{head}"] = 1
    return hint


def zones(instance: Instance, overlap: float = 0.25) -> dict[str, set[str]]:
    """Per rig, the holes of its row-sweep block plus ``overlap`` x a block's length of the sweep
    on either side (rig zones of a decomposition of large benches)."""
    order = sweep_order(instance)
    blocks = assign_blocks(instance, order)
    index = {tid: k for k, tid in enumerate(order)}
    out: dict[str, set[str]] = {}
    for r, blk in blocks.items():
        if not blk:
            out[r] = set()
            continue
        ks = [index[t] for t in blk]
        m = int(math.ceil(overlap * len(blk)))
        lo, hi = max(0, min(ks) - m), min(len(order), max(ks) + m + 1)
        out[r] = set(order[lo:hi]) | set(blk)
    return out


def add_block_legs(instance: Instance, oracle, arcs: Arcs, blocks: dict[str, list[str]]) -> int:
    """Ask the oracle for the start leg to the first hole and the park leg from the last hole of
    each rig's block when the tables lack them (tables only join a rig's start and park to the
    holes nearest to them), and for park legs from the last hole around every other hole's pile;
    returns how many options were added."""
    from ..motion.api import Endpoint
    from .arcs import make_option

    added = 0
    for r, blk in blocks.items():
        if not blk:
            continue
        first, last = blk[0], blk[-1]
        if not arcs.start[r].get(first):
            for b in arcs.headings[first]:
                tr = oracle.transition(r, Endpoint.start(r), Endpoint.hole(first, b))
                if tr is not None:
                    arcs.start[r].setdefault(first, []).append(make_option(tr, 0))
                    added += 1
        if not arcs.park[r].get(last):
            for a in arcs.headings[last]:
                tr = oracle.transition(r, Endpoint.hole(last, a), Endpoint.park(r))
                if tr is not None:
                    arcs.park[r].setdefault(last, []).append(make_option(tr, 0))
                    added += 1
        # the park leg runs when (nearly) every pile exists: also plan it around all of them
        everything = frozenset(t.id for t in instance.targets) - {last}
        opts = arcs.park[r].get(last, [])
        for a in sorted({o.origin.heading for o in opts if o.touches}):
            tr = oracle.transition(r, Endpoint.hole(last, a), Endpoint.park(r), everything)
            if tr is not None and not (frozenset(tr.touches) & everything):
                opts.append(make_option(tr, len(opts)))
                added += 1
    return added
