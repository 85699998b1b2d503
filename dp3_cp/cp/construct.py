"""A constructive row-sweep solution, given to CP-SAT as a hint.

Rows: holes sorted across the bench's principal axis (numpy SVD of the hole
cloud), split where the across-axis gap exceeds a third of the median
nearest-hole distance. The sweep visits the rows one after another, each in
alternating direction (a serpentine), and is cut into contiguous blocks of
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

import numpy as np

from ..instance import Instance
from .arcs import Arcs
from .model import PARK, START


def sweep_order(instance: Instance) -> list[str]:
    """Target ids in serpentine row order."""
    xy = np.array([[t.x, t.y] for t in instance.targets], dtype=float)
    ids = [t.id for t in instance.targets]
    if len(ids) <= 1:
        return ids
    c = xy - xy.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    along, across = c @ vt[0], c @ vt[1]
    d = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    np.fill_diagonal(d, np.inf)
    gap = np.median(d.min(axis=1)) / 3.0
    order = np.argsort(across, kind="stable")
    rows: list[list[int]] = [[int(order[0])]]
    for a, b in zip(order[:-1], order[1:]):
        if across[b] - across[a] > gap:
            rows.append([])
        rows[-1].append(int(b))
    out: list[str] = []
    for k, row in enumerate(rows):
        row.sort(key=lambda i: along[i], reverse=bool(k % 2))
        out += [ids[i] for i in row]
    return out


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


def row_sweep_hint(instance: Instance, arcs: Arcs) -> dict[str, int]:
    """Hint values by model variable name: arcs, skips, headings and the options along each block."""
    blocks = assign_blocks(instance, sweep_order(instance))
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
