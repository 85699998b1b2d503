"""Seeded rules and deliberate defects for generated benches (general layout of ``dp3 generate``).

``auto_rules`` (counts of holes per rule kind, drawn with ``seed + 1000``):

- ``drill_last``: that many holes, chosen at random among the (at most ``max(3 n, 6)``) holes with a
  straight way to a park pose clear of the other holes, nearest first (:func:`_open_to_park`; the
  nearest holes when there are too few), are drilled last;
- ``forbid``: one rig (at random; the bench needs two or more) must not drill a
  region of that many holes (the nearest holes around a random hole);
- ``headings``: that many holes (none of the drill-last ones: drilled after all their neighbours, a
  hole limited to two headings along its row has no way out past their piles) may only be drilled at two grid headings,
  opposite ones when both fit, from those where the footprint fits
  (:func:`dp3_cp.check.feasible_headings`).

``infeasible`` (:data:`dp3_cp.generate.INFEASIBLE_KINDS`), for benches that must
be diagnosed: ``forbidden_hole`` forbids one hole to every rig (``dp3 check``
finds it), ``park_blocked`` puts a 4 x 4 m obstacle on R1's park pose (``dp3
check`` finds it), ``walled_in`` walls one inner hole in with four obstacle walls
(0.5 m gaps at the corners, too narrow for any rig): its footprint fits, so only a
planner's reachability reasoning can tell that no rig can get there.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import shapely

from .check import feasible_headings
from .generate_params import GeneratorParams, _fail
from .geometry import footprint_polygons
from .instance import Instance, Pose, RigModel, angle_diff_deg

WALL_HALF_M = 14.5  #: half the inner size of the walled-in box (m): the footprint fits at the grid's axes
WALL_M = 1.0  #: wall thickness (m)
WALL_GAP_M = 0.5  #: gap between walls at the corners (m)


OPEN_TO_PARK_M = 10.0  #: a drill-last candidate's straight way to a park pose keeps this far from other holes


def _open_to_park(inst, xy: np.ndarray) -> tuple[np.ndarray, int]:
    """Hole indices, those with a straight way to a rig's park pose that passes no other hole closer than
    ``OPEN_TO_PARK_M`` first (how many: the second value), each group nearest its park pose first. The
    last hole drilled is left for a park pose with every other hole a pile around it, which a hole deep
    in the pattern rarely allows."""
    parks = np.array([[r.park.x, r.park.y] for r in inst.rigs])
    d = np.hypot(xy[:, None, 0] - parks[None, :, 0], xy[:, None, 1] - parks[None, :, 1])
    p = parks[d.argmin(axis=1)]  # each hole's nearest park pose
    seg = p - xy
    # distance of every hole q to the segment from hole h to its park pose (rows h, columns q)
    t = np.clip(((xy[None, :, :] - xy[:, None, :]) * seg[:, None, :]).sum(-1)
                / np.maximum((seg ** 2).sum(-1), 1e-9)[:, None], 0.0, 1.0)
    gap = np.hypot(*(xy[None, :, :] - xy[:, None, :] - t[..., None] * seg[:, None, :]).transpose(2, 0, 1))
    np.fill_diagonal(gap, np.inf)
    is_open = gap.min(axis=1) >= OPEN_TO_PARK_M
    return np.lexsort((d.min(axis=1), ~is_open)), int(is_open.sum())


def merge_rules(a: Mapping[str, Any], b: Mapping[str, Any]) -> dict[str, Any]:
    """Rules ``a`` and ``b`` together: drill_last and forbid lists united, heading limits of ``b`` win."""
    out: dict[str, Any] = {}
    last = list(dict.fromkeys(list(a.get("drill_last", [])) + list(b.get("drill_last", []))))
    if last:
        out["drill_last"] = last
    forbid: dict[str, list[str]] = {}
    for src in (a, b):
        for rid, tids in src.get("forbid", {}).items():
            forbid[rid] = list(dict.fromkeys(forbid.get(rid, []) + list(tids)))
    if forbid:
        out["forbid"] = forbid
    heads = {**a.get("headings", {}), **b.get("headings", {})}
    if heads:
        out["headings"] = heads
    return out


def auto_rules(p: GeneratorParams, inst: Instance) -> dict[str, Any]:
    """The seeded rules of ``p.auto_rules`` on the built bench ``inst`` (see the module docstring)."""
    rng = np.random.default_rng(p.seed + 1000)
    ids = [t.id for t in inst.targets]
    xy = np.array([[t.x, t.y] for t in inst.targets])
    out: dict[str, Any] = {}
    n = p.auto_rules.get("drill_last", 0)
    if n:
        if n >= len(ids):
            raise _fail("auto_rules.drill_last", f"expected fewer than the {len(ids)} holes, got {n}")
        order, n_open = _open_to_park(inst, xy)
        cap = max(3 * n, 6)
        near = order[:cap if n_open < n else min(cap, n_open)]  # only open ones when there are enough
        out["drill_last"] = [ids[k] for k in sorted(near[rng.choice(len(near), n, replace=False)])]
    n = p.auto_rules.get("forbid", 0)
    if n:
        if len(inst.rigs) < 2:
            raise _fail("auto_rules.forbid", "a seeded forbid rule needs at least 2 rigs")
        rig = inst.rigs[int(rng.integers(len(inst.rigs)))].id
        c = xy[int(rng.integers(len(ids)))]
        near = np.argsort(np.hypot(xy[:, 0] - c[0], xy[:, 1] - c[1]), kind="stable")[:n]
        out["forbid"] = {rig: [ids[k] for k in sorted(near)]}
    n = p.auto_rules.get("headings", 0)
    if n:
        fits = feasible_headings(inst)
        last = set(out.get("drill_last", []))  # a drill-last hole limited to two headings is often boxed in
        able = [k for k, t in enumerate(ids) if fits[t] and t not in last]
        heads: dict[str, list[float]] = {}
        for k in sorted(rng.choice(able, min(n, len(able)), replace=False)):
            ok = list(fits[ids[k]])
            h = ok[int(rng.integers(len(ok)))]
            opposite = [g for g in ok if abs(angle_diff_deg(g, h + 180.0)) < 1e-6]
            others = opposite or [g for g in ok if g != h]
            pair = [h] + ([others[int(rng.integers(len(others)))]] if others else [])
            heads[ids[k]] = sorted(pair)
        out["headings"] = heads
    return out


def _walls(cx: float, cy: float) -> list[np.ndarray]:
    """Four walls of a square box around (cx, cy), with gaps at the corners (vertex arrays, m)."""
    a, t, g = WALL_HALF_M, WALL_M, WALL_GAP_M
    boxes = [(-a - t, -a - t, a - g, -a), (a, -a - t, a + t, a - g),  # bottom, right
             (-a + g, a, a + t, a + t), (-a - t, -a + g, -a, a + t)]  # top, left
    return [np.asarray(shapely.box(cx + x0, cy + y0, cx + x1, cy + y1).exterior.coords)[:-1]
            for x0, y0, x1, y1 in boxes]


def apply_defect(p: GeneratorParams, ids: np.ndarray, holes: np.ndarray, obstacles: list[np.ndarray],
                 poses: list[tuple[Pose, Pose]], rig_ids: list[str], model: RigModel
                 ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], dict[str, Any]]:
    """Holes, obstacles and extra rules of the bench after its deliberate defect (none unless ``p.infeasible``)."""
    rng = np.random.default_rng(p.seed + 2000)
    if p.infeasible == "forbidden_hole":
        tid = str(ids[int(rng.integers(len(ids)))])
        return ids, holes, obstacles, {"forbid": {r: [tid] for r in rig_ids}}
    if p.infeasible == "park_blocked":
        q = poses[0][1]
        block = np.asarray(shapely.box(q.x - 2.0, q.y - 2.0, q.x + 2.0, q.y + 2.0).exterior.coords)[:-1]
        return ids, holes, obstacles + [block], {}
    if p.infeasible == "walled_in":
        rigs = np.array([footprint_polygons(np.array([q.x]), np.array([q.y]), np.array([q.heading]), model)[0]
                         for pair in poses for q in pair])
        others = shapely.union_all([shapely.Polygon(o) for o in obstacles]) if obstacles else None
        # the most central hole whose box meets no rig pose and no obstacle
        centre = holes.mean(axis=0)
        for k in np.argsort(np.hypot(holes[:, 0] - centre[0], holes[:, 1] - centre[1]), kind="stable"):
            cx, cy = holes[k]
            reach = shapely.box(cx - WALL_HALF_M - WALL_M - 3.0, cy - WALL_HALF_M - WALL_M - 3.0,
                                cx + WALL_HALF_M + WALL_M + 3.0, cy + WALL_HALF_M + WALL_M + 3.0)
            if shapely.intersects(reach, rigs).any() or (others is not None and reach.intersects(others)):
                continue
            keep = ~shapely.contains_xy(reach, holes[:, 0], holes[:, 1])
            keep[k] = True
            return ids[keep], holes[keep], obstacles + _walls(cx, cy), {}
        raise _fail("infeasible", "no hole has room for the walled-in box (16.5 m around it clear of rig poses)")
    return ids, holes, obstacles, {}
