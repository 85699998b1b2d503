"""Rules of space and time (RULES.md 16-19): geofence, obstacles, piles, rig overlap.

Every rig's motion is turned into a piecewise-linear trajectory of bit poses
over the whole plan (it stands on its start pose before its first move, where
its last move left it between moves, and on its last pose to the end of the
plan, or until ``removed_at_s``). Each stretch between two poses is split into
instants where the bit moves at most 0.1 m and the heading turns at most
0.5 deg. Rig-rig overlap is checked on the union of all rigs' instants, each
rig interpolated there, so that between two checked instants no rig moves
more than that either.

Cheap prefilters keep the exact shapely predicates to the few instants that
need them: a footprint whose bounding circle is clear of the geofence boundary
(``shapely.distance``; with a convex fence, its four corners inside), of every obstacle and pile (``STRtree.query`` with
``dwithin``) or of the other rig's circle needs no polygon test. The pile test
is the distance from the hole to the footprint rectangle, computed in the
rig's frame with numpy (an exact clamp; building a polygon per instant and
pile would cost far more).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from ..geometry import footprint_corners, footprint_polygons, wrap_angle
from ..instance import Instance, RigModel
from ..plan import G, H, T, X, Y
from .structure import Analysis, DrillRecord, RigRoute
from .violation import Collector

MAX_STEP_M = 0.1  #: m, largest bit motion between two checked instants
MAX_STEP_RAD = math.radians(0.5)  #: rad, largest turn between two checked instants
SHRINK = 1e-3  #: m, footprints are shrunk by this for geofence, obstacles and overlap
PILE_TOL = 1e-3  #: m, a footprint touches a pile below pile_radius - PILE_TOL
EXEMPT_TURN = math.radians(2.0)  #: rad, the reverse-out exemption ends beyond this turn
MAX_SUBSTEPS = 20000  #: bound on the instants of one stretch (a jump in a broken plan)


@dataclass
class Track:
    """Checked instants of one rig: time (s), bit pose (m, rad, heading unwrapped), leg, sample position.

    ``spos`` is the (fractional) sample index inside move ``leg``, or -1 while the
    rig stands before move ``leg`` (``leg == len(legs)``: after its last leg).
    """

    route: RigRoute
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    h: np.ndarray
    leg: np.ndarray
    spos: np.ndarray
    until: float  #: the footprint exists before this time (s)
    _starts: np.ndarray | None = None

    @property
    def model(self) -> RigModel:
        return self.route.model

    @property
    def rid(self) -> str:
        return self.route.rig.id

    def leg_at(self, k: int) -> int | None:
        """The leg in progress at instant ``k`` (the move itself, else the last leg started)."""
        if self.spos[k] >= 0:
            return int(self.leg[k])
        if self._starts is None:
            self._starts = np.array([leg.t_start for leg in self.route.plan.legs])
        j = int(np.searchsorted(self._starts, self.t[k], side="right")) - 1
        return j if j >= 0 else None


def _trajectory(route: RigRoute, horizon: float) -> tuple[np.ndarray, ...] | None:
    """Trajectory points (t, x, y, h, leg, spos) of a rig, before densifying."""
    s = route.rig.start
    n_legs = len(route.plan.legs)
    first_leg = route.moves[0][0] if route.moves else n_legs
    t0 = min(0.0, route.moves[0][1].path[0, T]) if route.moves else 0.0
    parts = [np.array([[t0, s.x, s.y, s.heading, first_leg, -1.0]])]
    last = parts[0][0]
    for i, m in route.moves:
        p = m.path
        if math.hypot(p[0, X] - last[1], p[0, Y] - last[2]) > 1e-9 or abs(wrap_angle(p[0, H] - last[3])) > 1e-12:
            parts.append(np.array([[max(p[0, T], last[0]), last[1], last[2], last[3], i, -1.0]]))
        block = np.empty((len(p), 6))
        block[:, :4] = p[:, [T, X, Y, H]]
        block[:, 4] = i
        block[:, 5] = np.arange(len(p))
        parts.append(block)
        last = block[-1]
    pts = np.concatenate(parts)
    pts[:, 0] = np.maximum.accumulate(pts[:, 0])
    pts[:, 3] = pts[0, 3] + np.concatenate([[0.0], np.cumsum(wrap_angle(np.diff(pts[:, 3])))])
    removed = route.removed_at
    end = horizon if removed is None else removed - 1e-6
    if removed is not None and pts[-1, 0] > end:
        if pts[0, 0] > end:
            return None
        cut = pts[-1].copy()  # the pose at the removal, interpolated; the rest is gone
        cut[0] = end
        cut[1:4] = [np.interp(end, pts[:, 0], pts[:, c]) for c in (1, 2, 3)]
        k = int(np.searchsorted(pts[:, 0], end, side="right")) - 1
        cut[4], cut[5] = pts[k, 4], pts[k, 5]
        pts = np.vstack([pts[pts[:, 0] < end], cut])
    if end > pts[-1, 0]:
        tail = pts[-1].copy()
        tail[0], tail[4], tail[5] = end, n_legs, -1.0
        pts = np.vstack([pts, tail])
    t, x, y, h, leg, spos = pts.T
    return t, x, y, h, leg.astype(int), spos


def _densify(route: RigRoute, horizon: float) -> Track | None:
    """Split every stretch of the trajectory into instants <= 0.1 m and <= 0.5 deg apart."""
    traj = _trajectory(route, horizon)
    until = math.inf if route.removed_at is None else route.removed_at
    if traj is None:
        return None
    t, x, y, h, leg, spos = traj
    if len(t) == 1:
        return Track(route, t, x, y, h, leg, spos, until)
    ds = np.hypot(np.diff(x), np.diff(y))
    dh = np.abs(np.diff(h))
    n = np.maximum(1, np.ceil(np.maximum(ds / MAX_STEP_M, dh / MAX_STEP_RAD) - 1e-9)).astype(int)
    n = np.minimum(n, MAX_SUBSTEPS)
    seg = np.repeat(np.arange(len(n)), n)
    f = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / n[seg]

    def lerp(a: np.ndarray) -> np.ndarray:
        return np.concatenate([a[seg] + f * (a[seg + 1] - a[seg]), a[-1:]])

    same = leg[seg] == leg[seg + 1]
    sp = np.concatenate([np.where(same, spos[seg] + f * (spos[seg + 1] - spos[seg]), spos[seg]), spos[-1:]])
    return Track(route, lerp(t), lerp(x), lerp(y), lerp(h), np.concatenate([leg[seg], leg[-1:]]), sp, until)


def _centres(x: np.ndarray, y: np.ndarray, h: np.ndarray, model: RigModel) -> tuple[np.ndarray, np.ndarray, float]:
    """Centres of the footprints (m) and the radius of their bounding circle (m)."""
    off = model.bit_to_front - model.length / 2.0
    return x + off * np.cos(h), y + off * np.sin(h), math.hypot(model.length / 2.0, model.width / 2.0)


def _depth(region, *shapes) -> float:
    """How deep (m) an offending region reaches: the larger of its thickness
    (``shapely.minimum_width``) and the farthest of its vertices from the boundary of
    ``shapes`` (the footprints it lies in; catches thin spikes reaching far in)."""
    if region is None or region.is_empty:
        return 0.0
    depth = float(shapely.length(shapely.minimum_width(region)))
    pts = shapely.points(shapely.get_coordinates(region))
    for s in shapes:
        depth = max(depth, float(shapely.distance(s.boundary, pts).max()))
    return depth


def _report(col: Collector, rule: str, track: Track, bad: np.ndarray, text, key=None, measure=None,
            worst: str = "deepest") -> None:
    """Report instants ``bad`` (indices into the track): one violation per leg with a count.

    The violation's time is the first bad instant of the leg; its message describes
    the worst instant by ``measure(k)`` (larger is worse) among up to 64 spread
    over the leg's bad instants (all of them when there are fewer).
    """
    if not bad.size:
        return
    legs = [track.leg_at(int(k)) for k in bad]
    groups: dict[int | None, list[int]] = {}
    for k, lg in zip(bad.tolist(), legs):
        groups.setdefault(lg, []).append(int(k))
    for lg, ks in groups.items():
        first = pick = ks[0]
        if measure is not None and len(ks) > 1:
            cand = [ks[j] for j in np.unique(np.linspace(0, len(ks) - 1, min(64, len(ks))).astype(int))]
            pick = max(cand, key=measure)
        msg = text(pick)
        if pick != first:
            msg += f"; {worst} at t={track.t[pick]:.3f} s"
        col.add(rule, track.rid, lg, track.t[first], msg, key=key, count=len(ks))


def check_spacetime(instance: Instance, analysis: Analysis, col: Collector) -> None:
    """Check rules 16-19 on dense instants of every rig's motion."""
    horizon = 0.0
    for r in analysis.routes:
        for _, m in r.moves:
            horizon = max(horizon, float(m.path[:, T].max()))
        if r.plan.legs:
            horizon = max(horizon, r.plan.t_end)
    tracks = [tr for tr in (_densify(r, horizon) for r in analysis.routes) if tr is not None]
    for tr in tracks:
        keep = tr.t < tr.until
        _check_fence(instance, tr, keep, col)
        _check_obstacles(instance, tr, keep, col)
    _check_piles(instance, analysis, tracks, col)
    _check_overlap(tracks, col)


def _check_fence(instance: Instance, tr: Track, keep: np.ndarray, col: Collector) -> None:
    fence = instance.geofence_polygon()
    shapely.prepare(fence)
    cx, cy, rad = _centres(tr.x, tr.y, tr.h, tr.model)
    clear = shapely.contains_xy(fence, cx, cy) & (shapely.distance(fence.exterior, shapely.points(cx, cy)) > rad)
    near = np.flatnonzero(keep & ~clear)
    if not near.size:
        return
    if shapely.equals(fence, shapely.convex_hull(fence)):
        # a convex fence holds a rectangle iff it holds its corners: test those first
        corners = footprint_corners(tr.x[near], tr.y[near], tr.h[near], tr.model, -SHRINK)
        inside = shapely.intersects_xy(fence, corners[..., 0].ravel(), corners[..., 1].ravel())
        near = near[~inside.reshape(-1, 4).all(axis=1)]
        if not near.size:
            return
    polys = footprint_polygons(tr.x[near], tr.y[near], tr.h[near], tr.model, -SHRINK)
    out = ~shapely.covers(fence, polys)
    bad = near[out]
    by_index = dict(zip(near.tolist(), polys))

    def depth(k: int) -> float:
        fp = by_index[int(k)]
        return _depth(shapely.difference(fp, fence), fp)

    def text(k: int) -> str:
        return (f"footprint at ({tr.x[k]:.3f}, {tr.y[k]:.3f}, {math.degrees(tr.h[k]) % 360:.2f} deg) "
                f"leaves the geofence by {depth(k):.3f} m (limit 0)")
    _report(col, "geofence", tr, bad, text, measure=depth)


def _check_obstacles(instance: Instance, tr: Track, keep: np.ndarray, col: Collector) -> None:
    obstacles = instance.obstacle_polygons()
    if not obstacles:
        return
    cx, cy, rad = _centres(tr.x, tr.y, tr.h, tr.model)
    tree = shapely.STRtree(obstacles)
    inst, obs = tree.query(shapely.points(cx, cy), predicate="dwithin", distance=rad)
    sel = keep[inst]
    inst, obs = inst[sel], obs[sel]
    if not inst.size:
        return
    polys = footprint_polygons(tr.x[inst], tr.y[inst], tr.h[inst], tr.model, -SHRINK)
    hit = shapely.intersects(polys, np.asarray(obstacles, dtype=object)[obs])
    for j in np.unique(obs[hit]):
        rows = np.flatnonzero(hit & (obs == j))
        order = np.argsort(inst[rows], kind="stable")
        rows = rows[order]
        first_poly = {int(inst[r]): polys[r] for r in rows}

        def depth(k: int, j=int(j), first_poly=first_poly) -> float:
            fp = first_poly[int(k)]
            return _depth(shapely.intersection(fp, obstacles[j]), fp, obstacles[j])

        def text(k: int, j=int(j), depth=depth) -> str:
            return (f"footprint at ({tr.x[k]:.3f}, {tr.y[k]:.3f}, {math.degrees(tr.h[k]) % 360:.2f} deg) "
                    f"meets obstacle {j} ({depth(k):.3f} m deep; limit 0)")
        _report(col, "obstacle", tr, inst[rows], text, key=int(j), measure=depth)


@dataclass
class _Pile:
    rec: DrillRecord
    x: float
    y: float
    radius: float
    exempt_leg: int  #: the move that leaves the hole (or len(legs))
    exempt_until: float  #: sample index in that move where the exemption ends


def _piles(instance: Instance, analysis: Analysis) -> list[_Pile]:
    routes = {r.rig.id: r for r in analysis.routes}
    targets = {t.id for t in instance.targets}
    out = []
    for d in analysis.piles():
        if d.target not in targets or d.rig not in routes:
            continue
        route = routes[d.rig]
        leave = next(((i, m) for i, m in route.moves if i > d.leg), None)
        if leave is None:
            leg, until = len(route.plan.legs), math.inf
        else:
            leg, p = leave[0], leave[1].path
            turned = np.abs(wrap_angle(p[:, H] - p[0, H])) > EXEMPT_TURN
            stop = np.flatnonzero((p[:, G] != -1.0) | turned)
            until = float(stop[0]) if stop.size else math.inf
        tg = instance.target(d.target)
        out.append(_Pile(d, tg.x, tg.y, route.model.pile_radius, leg, until))
    return out


def _check_piles(instance: Instance, analysis: Analysis, tracks: list[Track], col: Collector) -> None:
    piles = _piles(instance, analysis)
    if not piles:
        return
    pxy = np.array([[p.x, p.y] for p in piles])
    t_end = np.array([p.rec.t_end for p in piles])
    radius = np.array([p.radius for p in piles])
    pile_rig = np.array([p.rec.rig for p in piles], dtype=object)
    ex_leg = np.array([p.exempt_leg for p in piles])
    ex_until = np.array([p.exempt_until for p in piles])
    tree = shapely.STRtree(shapely.points(pxy))
    for tr in tracks:
        m = tr.model
        cx, cy, rad = _centres(tr.x, tr.y, tr.h, m)
        inst, pile = tree.query(shapely.points(cx, cy), predicate="dwithin", distance=rad + radius.max())
        sel = (tr.t[inst] < tr.until) & (tr.t[inst] >= t_end[pile])
        inst, pile = inst[sel], pile[sel]
        if not inst.size:
            continue
        # distance from the hole to the footprint rectangle, in the rig's frame
        c, s = np.cos(tr.h[inst]), np.sin(tr.h[inst])
        ex, ey = pxy[pile, 0] - tr.x[inst], pxy[pile, 1] - tr.y[inst]
        u, v = ex * c + ey * s, -ex * s + ey * c
        du = np.maximum(np.maximum(-m.bit_to_rear - u, u - m.bit_to_front), 0.0)
        dv = np.maximum(np.abs(v) - m.width / 2.0, 0.0)
        dist = np.hypot(du, dv)
        touch = dist < radius[pile] - PILE_TOL
        own = pile_rig[pile] == tr.rid
        if own.any():
            exempt = own & (tr.leg[inst] == ex_leg[pile]) & (tr.spos[inst] < ex_until[pile])
            touch &= ~exempt
        for j in np.unique(pile[touch]):
            rows = np.flatnonzero(touch & (pile == j))
            rows = rows[np.argsort(inst[rows], kind="stable")]
            d_of = dict(zip(inst[rows].tolist(), dist[rows].tolist()))
            p = piles[int(j)]

            def text(k: int, p=p, d_of=d_of) -> str:
                return (f"footprint {d_of[int(k)]:.3f} m from the pile of {p.rec.target} "
                        f"(drilled by {p.rec.rig}, pile since t={p.rec.t_end:.3f} s; must stay >= "
                        f"{p.radius - PILE_TOL:.3f} m)")
            _report(col, "pile", tr, inst[rows], text, key=p.rec.target, measure=lambda k, d_of=d_of: -d_of[int(k)],
                    worst="closest")


def _check_overlap(tracks: list[Track], col: Collector) -> None:
    if len(tracks) < 2:
        return
    grid = np.unique(np.concatenate([tr.t[tr.t < tr.until] for tr in tracks]))
    poses = []
    for tr in tracks:
        x, y, h = (np.interp(grid, tr.t, a) for a in (tr.x, tr.y, tr.h))
        cx, cy, rad = _centres(x, y, h, tr.model)
        poses.append((x, y, h, cx, cy, rad, grid < tr.until))
    for a in range(len(tracks)):
        for b in range(a + 1, len(tracks)):
            xa, ya, ha, cxa, cya, ra, act_a = poses[a]
            xb, yb, hb, cxb, cyb, rb, act_b = poses[b]
            cand = np.flatnonzero(act_a & act_b & (np.hypot(cxa - cxb, cya - cyb) < ra + rb))
            if not cand.size:
                continue
            pa = footprint_polygons(xa[cand], ya[cand], ha[cand], tracks[a].model, -SHRINK)
            pb = footprint_polygons(xb[cand], yb[cand], hb[cand], tracks[b].model, -SHRINK)
            hit = shapely.intersects(pa, pb)
            if not hit.any():
                continue
            _report_overlap(col, tracks[a], tracks[b], grid, cand[hit], pa[hit], pb[hit])


def _report_overlap(col: Collector, ta: Track, tb: Track, grid: np.ndarray, idx: np.ndarray,
                    pa: np.ndarray, pb: np.ndarray) -> None:
    """One violation per leg of rig a (and other rig b): first instant, deepest overlap found."""
    ka = np.searchsorted(ta.t, grid[idx], side="right") - 1  # instant of rig a at or before
    legs = [ta.leg_at(int(max(k, 0))) for k in ka]
    groups: dict[int | None, list[int]] = {}
    for n, lg in enumerate(legs):
        groups.setdefault(lg, []).append(n)

    def depth(n: int) -> float:
        return _depth(shapely.intersection(pa[n], pb[n]), pa[n], pb[n])
    for lg, ns in groups.items():
        cand = [ns[j] for j in np.unique(np.linspace(0, len(ns) - 1, min(64, len(ns))).astype(int))]
        n = max(cand, key=depth)
        where = f"; deepest at t={grid[idx[n]]:.3f} s" if n != ns[0] else ""
        col.add("rig-overlap", ta.rid, lg, grid[idx[ns[0]]],
                f"footprints of {ta.rid} and {tb.rid} overlap ({depth(n):.3f} m deep, "
                f"{shapely.area(shapely.intersection(pa[n], pb[n])):.3f} m2; limit 0){where}",
                key=tb.rid, count=len(ns))
