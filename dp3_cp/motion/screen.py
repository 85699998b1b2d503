"""Quick exact rejection of candidate words before they are sampled.

The middle and the last sample of each segment of a word (at ``step`` m, where
:func:`~.path.sample` puts them) are computed directly from the segment end poses and
:func:`~.spiral.points_at`, no sampling. They agree with the sampled ones to ~1e-11 m,
so a test that fails on them with 1e-6 m of slack fails on the sampling too: a word
rejected here is one the full tests reject (the full tests still decide for the rest).

:func:`key_poses` does it for one word; :class:`TierScreen` for every word of a tier's
candidate list at once (the spiral-line-spiral solutions as arrays, the prefixes'
key poses shared), giving per solution whether the footprint lands on the origin
pile (:attr:`TierScreen.origin`) and, for an origin pose, whether it leaves the
fence or meets an obstacle (:meth:`TierScreen.world_blocked`). Vectorised by hand
in numpy: the poses are a few arithmetic lines per segment, for thousands of words.

Lengths in metres, headings in radians.
"""
from __future__ import annotations

import math

import numpy as np
import shapely

from ..instance import RigModel
from . import path as pth
from . import spiral

SLACK = 1e-6  #: m: key poses are this close to the samples (far closer in fact)


def origin_pile_distance(x: np.ndarray, y: np.ndarray, h: np.ndarray, model: RigModel) -> np.ndarray:
    """Distances (m) from the origin hole (0, 0) to the footprints at poses ``(x, y, h)`` of the origin's frame."""
    ch, sh = np.cos(h), np.sin(h)
    u = -x * ch - y * sh
    v = x * sh - y * ch
    du = np.maximum(np.maximum(-model.bit_to_rear - u, u - model.bit_to_front), 0.0)
    dv = np.maximum(np.abs(v) - model.width / 2.0, 0.0)
    return np.hypot(du, dv)


def key_poses(segments, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The middle and the last sample of each segment of a word from the origin's frame: segment
    indices (of the cleaned word) and local poses ``x, y`` (m), ``h`` (rad)."""
    segs = pth.clean(segments)
    if not segs:
        e = np.zeros(0)
        return np.zeros(0, int), e, e, e
    ks, ss = [], []
    for k, sg in enumerate(segs):  # the sample indices of path.sample: s_j = L j / n, j = 1..n
        n = max(1, math.ceil(sg.length / step - 1e-9))
        for j in sorted({(n + 1) // 2, n}):
            ks.append(k)
            ss.append(sg.length * j / n)
    nseg = len(segs)
    al = np.array([sg.alpha for sg in segs])
    ln = np.array([sg.length for sg in segs])
    gear = np.array([sg.gear for sg in segs], float)
    kk, sj = np.array(ks, dtype=int), np.array(ss)
    # each segment's end in its own start frame, then the key samples, in one quadrature
    px, py = spiral.points_at(np.concatenate([al, al[kk]]), np.concatenate([ln, ln[kk]]), np.concatenate([ln, sj]))
    starts = np.empty((nseg, 3))
    x = y = h = 0.0
    for k, (ox, oy) in enumerate(zip(px[:nseg].tolist(), py[:nseg].tolist())):
        starts[k] = x, y, h
        c, s = math.cos(h), math.sin(h)
        x, y, h = x + gear[k] * (c * ox - s * oy), y + gear[k] * (s * ox + c * oy), h + al[k]
    px, py = px[nseg:], py[nseg:]
    st = starts[kk]
    c, s = np.cos(st[:, 2]), np.sin(st[:, 2])
    return (kk, st[:, 0] + gear[kk] * (c * px - s * py), st[:, 1] + gear[kk] * (s * px + c * py),
            st[:, 2] + spiral.heading(al[kk], ln[kk], sj))


def origin_blocked(segments, exempt: int, model: RigModel, touch: float, step: float) -> bool:
    """The footprint at the middle or the last sample of some segment after the first ``exempt`` (the
    straight back-out) comes within ``touch`` m (less the slack) of the origin hole at (0, 0)."""
    k, x, y, h = key_poses(segments, step)
    after = k >= exempt
    if not after.any():
        return False
    return bool(origin_pile_distance(x[after], y[after], h[after], model).min() < touch - SLACK)


def place(x: np.ndarray, y: np.ndarray, h: np.ndarray, ox, oy, oh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local poses placed at origin poses (arrays broadcast)."""
    c, s = np.cos(oh), np.sin(oh)
    return ox + c * x - s * y, oy + s * x + c * y, oh + h


class PrefixKeys:
    """The key poses of a tier's manoeuvre prefixes (the same for every goal), flattened: ``x, y, h``
    with ``owner`` (prefix index) and ``after`` (on a segment past the prefix's straight back-out);
    ``origin_min`` (P,): each prefix's least distance (m) from the origin hole past its back-out, over
    its key poses and over its samples.

    The samples are those :func:`~.path.sample` puts on the prefix at the start of any word (a word's
    sampling begins with its prefix's, to the last bit), so a prefix that comes within the pile
    distance there fails the sampled origin test of every word made of it. More than half the origin
    failures of small rigs' words lie on their prefix (turns right after the back-out); this finds
    them once per prefix instead of once per word sampled. ``samples`` (S, 3) and ``sample_owner`` (S,):
    those samples ``x, y, h`` of every prefix but its last one (the last sample of a word is snapped to its
    goal when placed; no other is), for the test of a query's piles (:meth:`piles_met`)."""

    def __init__(self, prefixes, model: RigModel, step: float):
        keys = [key_poses(pf.segments, step) for pf in prefixes]
        self.n = len(prefixes)
        self.owner = np.concatenate([np.full(len(k[0]), p, int) for p, k in enumerate(keys)] + [np.zeros(0, int)])
        self.x, self.y, self.h = (np.concatenate([k[i] for k in keys] + [np.zeros(0)]) for i in (1, 2, 3))
        exempt = np.array([pf.exempt for pf in prefixes], int)
        self.after = np.concatenate([k[0] for k in keys] + [np.zeros(0, int)]) >= exempt[self.owner]
        d = origin_pile_distance(self.x, self.y, self.h, model)
        self.origin_min = np.full(self.n, np.inf)
        np.minimum.at(self.origin_min, self.owner[self.after], d[self.after])
        samples, owners = [np.zeros((0, 3))], [np.zeros(0, int)]
        for p, pf in enumerate(prefixes):
            if not pth.clean(pf.segments):
                continue
            path, seg_of = pth.sample(pf.segments, model, step)
            samples.append(path[:-1, 1:4])
            owners.append(np.full(len(path) - 1, p))
            if len(pth.clean(pf.segments)) > pf.exempt:
                past = path[seg_of >= pf.exempt]
                self.origin_min[p] = min(self.origin_min[p],
                                         origin_pile_distance(past[:, 1], past[:, 2], past[:, 3], model).min())
        self.samples, self.sample_owner = np.concatenate(samples), np.concatenate(owners)
        self.sample_reach = float(np.hypot(self.samples[:, 0], self.samples[:, 1]).max()) if len(self.samples) else 0.0
        self._tree: tuple | None = None  #: (footprint size, STRtree over footprint centres, half diagonal)

    def piles_met(self, world, o, holes: np.ndarray) -> np.ndarray:
        """Per prefix (P,): whether its samples placed at origin pose ``o`` (as a placed word's are, to the
        last bit) put the footprint within the touch distance of a hole of ``holes`` (indices into
        ``world``): every word made of that prefix fails the pile test of a query avoiding those holes.

        Only the (sample, hole) pairs whose footprint centre lies within the footprint's half diagonal plus
        the touch distance of the hole can meet (an STRtree over the samples' footprint centres in the
        origin's frame finds them); those are measured as before, in the world frame."""
        met = np.zeros(self.n, bool)
        near = holes[np.hypot(world.tx[holes] - o.x, world.ty[holes] - o.y)
                     < self.sample_reach + world.circumradius + world.touch_dist]
        if not len(near) or not len(self.samples):
            return met
        c, s = math.cos(o.heading), math.sin(o.heading)
        dx, dy = world.tx[near] - o.x, world.ty[near] - o.y
        tree, reach = self._centre_tree(world)
        hole, smp = tree.query(shapely.points(c * dx + s * dy, -s * dx + c * dy), predicate="dwithin",
                               distance=reach + world.touch_dist + 1e-3)
        if not len(smp):
            return met
        lx, ly, lh = self.samples[smp, 0], self.samples[smp, 1], self.samples[smp, 2]
        x, y, h = o.x + c * lx - s * ly, o.y + s * lx + c * ly, o.heading + lh
        d = world.pair_distances(near[hole], x, y, h)
        met[np.unique(self.sample_owner[smp[d < world.touch_dist]])] = True
        return met

    def _centre_tree(self, world) -> tuple[shapely.STRtree, float]:
        """An STRtree over the samples' footprint centres (origin's frame) and the footprint's half
        diagonal (m), of ``world``'s footprint (built once per footprint size)."""
        m = world.model
        key = (m.bit_to_front, m.bit_to_rear, m.width)
        if self._tree is None or self._tree[0] != key:
            mid = (m.bit_to_front - m.bit_to_rear) / 2.0
            cx = self.samples[:, 0] + mid * np.cos(self.samples[:, 2])
            cy = self.samples[:, 1] + mid * np.sin(self.samples[:, 2])
            half = math.hypot((m.bit_to_front + m.bit_to_rear) / 2.0, m.width / 2.0)
            self._tree = (key, shapely.STRtree(shapely.points(cx, cy)), half)
        return self._tree[1], self._tree[2]


_PREFIX_KEYS: dict[tuple, PrefixKeys] = {}


def prefix_keys(lst, model: RigModel, step: float) -> PrefixKeys:
    """The (kept) :class:`PrefixKeys` of a tier list's prefixes (keyed by the prefix list, one per tier)."""
    key = (id(lst.prefixes), model.name, step)
    hit = _PREFIX_KEYS.get(key)
    if hit is None or hit.n != len(lst.prefixes):
        hit = _PREFIX_KEYS[key] = PrefixKeys(lst.prefixes, model, step)
        hit.prefixes = lst.prefixes  # keeps the list alive, so its id is not reused
    return hit


class TierScreen:
    """The key poses of every word of one tier list (see module doc), computed once for all of them.

    Made by :func:`screen_lists` for the lists of one tier: ``pre`` the prefixes' key poses, ``keys`` the
    solutions' (:func:`_key_arrays`), ``pk`` each solution's prefix; ``touch`` (m): the origin-pile
    distance to keep; ``leave``: the words leave a pile (the origin test applies).
    """

    def __init__(self, pre: PrefixKeys, keys: tuple, pk: np.ndarray, model: RigModel, touch: float, leave: bool):
        self.pre, self.pk = pre, pk  # the prefixes' key poses (shared by every solution of a prefix)
        self.x, self.y, self.h, self.valid, last = keys
        nsol = len(pk)
        self.world_valid = self.valid.copy()  # the word's last key pose is its destination: left out
        has = last >= 0
        self.world_valid[np.flatnonzero(has), last[has]] = False
        self.has_tail = has  #: solutions with some spiral-line-spiral segment (the others are not screened)
        self.origin = np.zeros(nsol, bool)
        if leave and nsol:
            d = np.where(self.valid, origin_pile_distance(self.x, self.y, self.h, model), np.inf).min(axis=1)
            self.origin = (np.minimum(d, pre.origin_min[pk]) < touch - SLACK) & has
        self._world: dict[tuple, np.ndarray] = {}

    def world_blocked(self, world, ox: float, oy: float, oh: float) -> np.ndarray:
        """Per solution: some key pose of the word placed at origin ``(ox, oy, oh)`` (its last one left out)
        puts the footprint, grown by the margin less the slack, outside the fence or on an obstacle."""
        key = (ox, oy, oh, id(world))
        if key not in self._world:
            world_blocked_screens([self], world, [(ox, oy, oh)])
        return self._world[key]

    def world_blocked_many(self, world, j: int, ox: np.ndarray, oy: np.ndarray, oh: np.ndarray) -> np.ndarray:
        """Per origin (R,): :meth:`world_blocked` of solution ``j`` at each origin."""
        if not self.has_tail[j]:
            return np.zeros(len(ox), bool)
        own = self.pre.owner == self.pk[j]
        px, py, ph = self.pre.x[own], self.pre.y[own], self.pre.h[own]
        m = self.world_valid[j]
        lx = np.concatenate([px, self.x[j, m]])
        ly = np.concatenate([py, self.y[j, m]])
        lh = np.concatenate([ph, self.h[j, m]])
        wx, wy, wh = place(lx[None, :], ly[None, :], lh[None, :], ox[:, None], oy[:, None], oh[:, None])
        return world.poses_surely_blocked(wx, wy, wh, SLACK)


def _blocked(world, x: np.ndarray, y: np.ndarray, h: np.ndarray, owner: np.ndarray, n: int) -> np.ndarray:
    """Per owner (n,): some of its poses puts the footprint (grown by the margin less the slack) outside
    the fence or on an obstacle; poses whose bit is in the world's safe raster are clear at once."""
    bad = np.zeros(n, bool)
    unclear = ~world.bits_clear(x, y) if len(x) else np.zeros(0, bool)
    if unclear.any():
        fail = ~world.footprints_ok(x[unclear], y[unclear], h[unclear], SLACK)
        bad[owner[unclear][fail]] = True
    return bad


def _key_arrays(sol, pk: np.ndarray, gk: np.ndarray, ends: np.ndarray, step: float) -> tuple:
    """The key poses (nsol, 6) of the spiral-line-spiral part of each solution placed at its prefix's
    end: ``x, y, h``, which are real (``valid``), and the column of each one's last real pose (-1: none)."""
    nsol = len(pk)
    gk = np.asarray(gk, float)
    x0, y0, h0 = (ends[pk, i] for i in range(3))
    xs, ys, hs, ws = [], [], [], []
    last = np.full(nsol, -1)
    for al, ln in ((sol.a1, sol.l1), (np.zeros(nsol), sol.d), (sol.a2, sol.l2)):
        valid = ln > pth.EPS_LEN
        n = np.maximum(1, np.ceil(ln / step - 1e-9)).astype(int)
        mid = (n + 1) // 2
        for j, ok in ((mid, valid & (mid != n)), (n, valid)):
            s = ln * j / n
            px, py = spiral.points_at(al, ln, s)
            c, sn = np.cos(h0), np.sin(h0)
            xs.append(x0 + gk * (c * px - sn * py))
            ys.append(y0 + gk * (sn * px + c * py))
            hs.append(h0 + spiral.heading(al, ln, s))
            ws.append(ok)
        last = np.where(valid, len(xs) - 1, last)
        ex, ey = spiral.points_at(al, ln, ln)
        c, sn = np.cos(h0), np.sin(h0)
        x0 = np.where(valid, x0 + gk * (c * ex - sn * ey), x0)
        y0 = np.where(valid, y0 + gk * (sn * ex + c * ey), y0)
        h0 = np.where(valid, h0 + al, h0)
    if not nsol:
        z = np.zeros((0, 6))
        return z, z.copy(), z.copy(), np.zeros((0, 6), bool), last
    return np.column_stack(xs), np.column_stack(ys), np.column_stack(hs), np.column_stack(ws), last


def screen_lists(lists: list, model: RigModel, step: float, touch: float, leave: bool) -> None:
    """Give every tier list of ``lists`` (one tier, one prefix list) without one its :class:`TierScreen`, the
    key poses of all their words computed in one vectorised pass (the same screens as one list at a time)."""
    todo = [lst for lst in lists if lst.screen is None]
    if not todo:
        return
    sizes = [len(lst.sol.k) for lst in todo]
    live = [lst for lst, n in zip(todo, sizes) if n]
    cat = type(todo[0].sol)(*(np.concatenate([getattr(lst.sol, f) for lst in live] + [np.zeros(0)])
                              for f in ("k", "a1", "l1", "d", "a2", "l2", "q")))
    pk = np.concatenate([lst.pk for lst in live] + [np.zeros(0, int)]).astype(int)
    gk = np.concatenate([lst.gk for lst in live] + [np.zeros(0)])
    keys = _key_arrays(cat, pk, gk, todo[0].ends, step)
    pre = prefix_keys(todo[0], model, step)
    at = 0
    for lst, n in zip(todo, sizes):
        part = slice(at, at + n)
        lst.screen = TierScreen(pre, tuple(k[part] for k in keys), pk[part], model, touch, leave)
        at += n


def world_blocked_screens(screens: list[TierScreen], world, origins: list[tuple[float, float, float]]) -> None:
    """:meth:`TierScreen.world_blocked` of each screen (of one tier) at its origin, all in one world test."""
    if not screens:
        return
    pre = screens[0].pre
    ox, oy, oh = (np.array([o[i] for o in origins]) for i in range(3))
    nl = len(screens)
    # every prefix key pose at every origin: owner (screen, prefix)
    px, py, ph = place(pre.x[None, :], pre.y[None, :], pre.h[None, :], ox[:, None], oy[:, None], oh[:, None])
    powner = (np.arange(nl)[:, None] * pre.n + pre.owner[None, :]).ravel()
    pblock = _blocked(world, px.ravel(), py.ravel(), ph.ravel(), powner, nl * pre.n).reshape(nl, pre.n)
    cells = [np.nonzero(scr.world_valid) for scr in screens]
    base = np.concatenate([[0], np.cumsum([len(scr.x) for scr in screens])])
    own = np.concatenate([np.full(len(r), i) for i, (r, _) in enumerate(cells)])
    x, y, h = (np.concatenate([getattr(scr, a)[r, c] for scr, (r, c) in zip(screens, cells)]) for a in "xyh")
    sol_row = np.concatenate([b + r for b, (r, _) in zip(base, cells)])
    bad = _blocked(world, *place(x, y, h, ox[own], oy[own], oh[own]), sol_row, int(base[-1]))
    for i, scr in enumerate(screens):
        scr._world[(*origins[i], id(world))] = (bad[base[i]:base[i + 1]] | pblock[i][scr.pk]) & scr.has_tail
