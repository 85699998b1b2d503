"""Spatial facts the CP-SAT model needs besides the transitions: which footprints
standing on holes, start and park poses overlap, and which piles the start and
park footprints touch.

Footprints come from the oracle (``MotionOracle.footprint``), pairs from one
vectorised shapely STRtree query. With several rig models a hole-heading pair
counts as overlapping when the footprints of any two models overlap (a
conservative choice). Piles use the largest ``pile_radius`` of the fleet.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.strtree import STRtree

from ..instance import Instance
from ..motion.api import Endpoint, MotionOracle
from .arcs import Arcs

PILE_TOL_M = 1e-3  #: as the verifier: a pile is touched below pile_radius - 1 mm


@dataclass
class Space:
    """``dwell_pairs``: (i, a, j, b) with i < j whose hole footprints overlap;
    ``pose_dwell[(r, kind)]``: (j, b) overlapping rig r's start or park footprint;
    ``pose_pairs``: (r1, kind1, r2, kind2) start/park footprints of two rigs that overlap;
    ``pose_piles[(r, kind)]``: holes whose pile rig r's start or park footprint touches."""

    dwell_pairs: set[tuple[str, int, str, int]]
    pose_dwell: dict[tuple[str, str], set[tuple[str, int]]]
    pose_pairs: set[tuple[str, str, str, str]]
    pose_piles: dict[tuple[str, str], frozenset[str]]


def build_space(instance: Instance, oracle: MotionOracle, arcs: Arcs) -> Space:
    """Compute the overlap pairs and the start/park pile hit-sets of an instance."""
    keys: list[tuple[str, int]] = []
    geoms = []
    for g, rigs in arcs.groups.items():
        for tid, hs in arcs.headings.items():
            for b in hs:
                keys.append((tid, b))
                geoms.append(oracle.footprint(Endpoint.hole(tid, b), rigs[0]))
    poses: list[tuple[str, str]] = []
    pose_geoms = []
    for rig in instance.rigs:
        for kind, ep in (("start", Endpoint.start(rig.id)), ("park", Endpoint.park(rig.id))):
            poses.append((rig.id, kind))
            pose_geoms.append(oracle.footprint(ep, rig.id))
    geoms_a = np.array(geoms, dtype=object)
    dwell_pairs: set[tuple[str, int, str, int]] = set()
    if len(geoms_a):
        tree = STRtree(geoms_a)
        left, right = tree.query(geoms_a, predicate="intersects")
        for p, q in zip(left.tolist(), right.tolist()):
            (i, a), (j, b) = keys[p], keys[q]
            if i < j:
                dwell_pairs.add((i, a, j, b))
            elif j < i:
                dwell_pairs.add((j, b, i, a))
    pose_dwell: dict[tuple[str, str], set[tuple[str, int]]] = {p: set() for p in poses}
    if len(geoms_a) and pose_geoms:
        pidx, gidx = tree.query(np.array(pose_geoms, dtype=object), predicate="intersects")
        for p, q in zip(pidx.tolist(), gidx.tolist()):
            pose_dwell[poses[p]].add(keys[q])
    pose_pairs: set[tuple[str, str, str, str]] = set()
    for p in range(len(poses)):
        for q in range(p + 1, len(poses)):
            if poses[p][0] != poses[q][0] and pose_geoms[p].intersects(pose_geoms[q]):
                pose_pairs.add((*poses[p], *poses[q]))
    radius = max(m.pile_radius for m in instance.models.values())
    pts = shapely.points(np.array([[t.x, t.y] for t in instance.targets]))
    ids = [t.id for t in instance.targets]
    pose_piles: dict[tuple[str, str], frozenset[str]] = {}
    for p, geom in zip(poses, pose_geoms):
        d = shapely.distance(geom, pts)
        pose_piles[p] = frozenset(ids[k] for k in np.nonzero(d < radius - PILE_TOL_M)[0])
    return Space(dwell_pairs, pose_dwell, pose_pairs, pose_piles)
