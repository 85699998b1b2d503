"""Closed-form candidate paths of cubic spirals and lines, in the origin's local frame.

The planner works in the frame of the origin pose (bit at (0, 0), heading 0)
and lists every candidate word it finds to the goal pose, fastest first; the
collision world then picks the first one that is clear (see ``oracle.py``).
Its answer depends only on the relative pose, so it is cached by it.

The core solver connects two poses by **spiral - line - spiral** in one gear
(a curvature-continuous analogue of a Dubins word, as in the planner of
Liang et al. 2005): the first spiral turns by ``a1``, the line runs straight,
the second spiral turns by ``a2 = dtheta - a1`` (``dtheta`` the heading change
with 0 or +-1 extra full turn); the spirals have ``scale`` times the minimal
length ``3 |a| / (2 kappa_max)``. For a given ``a1`` the end headings agree by
construction and the line's direction is fixed, so the position matches when
the residual is parallel to the line: a 1-D root search on ``a1`` (grid
bracketing on tabulated spiral integrals, then secant refinement on the exact
quadrature), keeping roots with a line of length >= 0.

Candidate families, tried in tiers (a tier is used only when every candidate of
the tiers before it collides; within a tier the fastest clear one wins):

tier 1
  * ``sls-F`` / ``sls-R``: one spiral-line-spiral word forward or reverse (from
    a start pose);
  * ``back+sls-R`` / ``back+sls-F``: leaving a hole, back straight out by ``d0``
    (at least ``bit_to_front + pile_radius + margin``, so the origin pile is
    clear before the rig turns), then one word in reverse (no cusp: backing into
    the next hole of a row, reverse lane changes) or forward (one cusp: to a
    hole of another row, to park);
  * ``turn+sls``: after the back-out (or from a start pose), one cubic-spiral turn
    by ``beta`` in either gear, then a word in either gear (three-point turns);
tier 2
  * ``turn2+sls``: two turns of opposite gears then a word (turning around in
    little space, up to three cusps);
tier 3
  * ``turn3+sls``: three alternating turns then a word (tight turnarounds near a
    fence).

A tier's candidate list is built on demand (:meth:`LocalPlanner.iter_candidates`):
the roots are all found at once, the words are made in order of duration only as
far as a caller reads them, with the same result as the whole list.

Everything here is deterministic: fixed grids, fixed orders, ties broken by the
order of generation.
"""
from __future__ import annotations

import bisect
import collections
import math
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from ..instance import RigModel
from . import path as pth
from . import spiral
from .path import Segment

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Candidate:
    """A word from the origin to the goal, with its duration (s), length (m) and cusps."""

    segments: tuple[Segment, ...]
    duration_s: float
    length_m: float
    cusps: int
    family: str
    exempt_segments: int = 0  #: leading segments that back straight out of a hole (origin pile exempt)
    prefix: tuple[Segment, ...] = ()  #: the segments before the final spiral-line-spiral word
    sls_gear: int = 1  #: gear of the final word
    sls_scales: tuple[float, float] | None = None  #: its spiral scales (None: a straight line)
    sls_alpha1: float = 0.0  #: its first turn (rad)
    sls_delta: float = 0.0  #: its total turn (rad)
    sol_index: int = field(default=-1, compare=False)  #: its row in the tier list's solutions (-1: none)


@dataclass(frozen=True)
class PlannerParams:
    """Settings of the candidate families (lengths m, angles rad).

    ``backout_extra``: back-out lengths beyond the minimum tried before a forward or
    reverse word; ``turn_angles``: heading changes of the intermediate turns;
    ``spiral_scales``: spiral lengths as multiples of the minimal length;
    ``grid_step``: bracketing grid of the root search on the first turn angle;
    ``max_turn``: largest heading change of one spiral; ``multi_turn_angles``: turns of
    the multi-cusp tiers; ``max_candidates``, ``slack_factor``, ``slack_s``: how many
    candidates of a tier are kept (see :meth:`LocalPlanner.candidates`); ``cache_size``: how
    many relative poses' candidate lists are kept.
    """

    margin: float = 0.08
    backout_extra: tuple[float, ...] = (0.0, 2.0, 4.0, 7.0, 11.0)
    turn_backout_extra: tuple[float, ...] = (0.0,)
    turn_angles: tuple[float, ...] = (math.pi / 4, math.pi / 2)
    spiral_scales: tuple[tuple[float, float], ...] = ((1.0, 1.0), (1.6, 1.6))
    grid_step: float = math.radians(2.0)
    max_turn: float = 1.25 * math.pi
    multi_turn_angles: tuple[float, ...] = (math.pi / 4, math.pi / 2)
    max_candidates: int = 40
    slack_factor: float = 3.0
    slack_s: float = 60.0
    cache_size: int = 20000


@lru_cache(maxsize=1)
def _integral_table() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.linspace(-2.5 * math.pi, 2.5 * math.pi, 20001)
    c, s = spiral.unit_integrals(a)
    return a, c, s


@lru_cache(maxsize=8)
def _grid_terms(max_turn: float, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """cos, sin and ``G(a) = |a| (cos a S(a) - sin a C(a))`` (exact quadrature) on the bracketing grid."""
    grid = np.arange(-max_turn, max_turn + 1e-12, step)
    c, s = spiral.unit_integrals(grid)
    cg, sg = np.cos(grid), np.sin(grid)
    return cg, sg, np.abs(grid) * (cg * s - sg * c)


@lru_cache(maxsize=1)
def _h_values() -> np.ndarray:
    a, _, s = _integral_table()
    return np.abs(a) * s


def _h_table(alpha: np.ndarray) -> np.ndarray:
    """``H(a) = |a| S(a)`` linearly interpolated on the table (for bracketing roots only)."""
    a, h = _integral_table()[0], _h_values()
    u = (np.asarray(alpha, float) - a[0]) * ((len(a) - 1) / (a[-1] - a[0]))
    i = np.clip(u.astype(np.int64), 0, len(a) - 2)
    w = u - i
    return h[i] + w * (h[i + 1] - h[i])


def _residual(alpha1, delta, rx, ry, k1, k2):
    """Cross product of the line direction with the residual vector, and the line length (exact quadrature)."""
    c1, s1 = spiral.unit_integrals(alpha1)
    ca, sa = np.cos(alpha1), np.sin(alpha1)
    a2 = delta - alpha1
    c2, s2 = spiral.unit_integrals(a2)
    l1, l2 = k1 * np.abs(alpha1), k2 * np.abs(a2)
    e1x, e1y = l1 * c1, l1 * s1
    e2x, e2y = l2 * c2, l2 * s2
    qx = rx - e1x - (ca * e2x - sa * e2y)
    qy = ry - e1y - (sa * e2x + ca * e2y)
    return -qx * sa + qy * ca, qx * ca + qy * sa


BRACKET_ROWS = 1024  #: rows of the tabulated residual handled at once (arrays that stay in the CPU's cache)


def _brackets(RX: np.ndarray, RY: np.ndarray, cosg: np.ndarray, sing: np.ndarray, shared: np.ndarray,
              inv: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray, np.ndarray]:
    """The grid intervals where the tabulated residual ``f = RY cos g - RX sin g - shared[inv]`` changes sign
    or is zero at the first point: ``((f at the left point, f at the right one), row, left grid index)``,
    rows in order and grid points in order within a row, in blocks of :data:`BRACKET_ROWS` rows."""
    n, w = len(RX), len(cosg)
    rows, cols, flo, fhi = [], [], [], []
    for a in range(0, n, BRACKET_ROWS):
        b = min(n, a + BRACKET_ROWS)
        f = RY[a:b, None] * cosg[None, :]
        f -= RX[a:b, None] * sing[None, :]
        f -= shared[inv[a:b]]
        pos, neg = f > 0.0, f < 0.0
        # a sign change between two grid points, or a zero on the first of them
        brk = (pos[:, :-1] & neg[:, 1:]) | (neg[:, :-1] & pos[:, 1:]) | ~(pos[:, :-1] | neg[:, :-1])
        flat = np.flatnonzero(brk)
        r, c = flat // (w - 1), flat % (w - 1)
        rows.append(r + a)
        cols.append(c)
        flo.append(f[r, c])
        fhi.append(f[r, c + 1])
    cat = (lambda xs, dt: np.concatenate(xs) if xs else np.zeros(0, dt))
    return (cat(flo, float), cat(fhi, float)), cat(rows, np.int64), cat(cols, np.int64)


@dataclass(frozen=True)
class SlsSolutions:
    """Spiral-line-spiral solutions as arrays: start index, turn angles (rad), lengths (m)."""

    k: np.ndarray
    a1: np.ndarray
    l1: np.ndarray
    d: np.ndarray
    a2: np.ndarray
    l2: np.ndarray
    q: np.ndarray  #: index of the spiral scale pair (-1: the exact straight line)

    def segments(self, j: int, gear: int) -> tuple[Segment, ...]:
        return pth.clean((Segment(gear, float(self.a1[j]), float(self.l1[j])),
                          Segment(gear, 0.0, float(self.d[j])),
                          Segment(gear, float(self.a2[j]), float(self.l2[j]))))

    @property
    def length(self) -> np.ndarray:
        return self.l1 + self.d + self.l2


def solve_sls(starts: np.ndarray, goal, gears: np.ndarray, kappa_max: float,
              params: PlannerParams) -> SlsSolutions:
    """All spiral-line-spiral words from each start pose ``starts[k]`` (K, 3) to ``goal`` in ``gears[k]``.

    ``goal``: one pose (x, y, heading) or one per row (K, 3). Vectorised over (start, gear) rows,
    spiral scales, heading windings and the bracketing grid; each turn is limited to
    ``params.max_turn`` rad. ``k`` of the result indexes the rows; every row's solutions are the ones
    it has alone (element-wise arithmetic), in the same order (lines first, then roots, rows in order).
    """
    starts = np.atleast_2d(np.asarray(starts, float))
    gears = np.asarray(gears)
    g = np.asarray(goal, float)
    gx, gy, gh = (g[..., 0], g[..., 1], g[..., 2])
    dx, dy = gx - starts[:, 0], gy - starts[:, 1]
    c, s = np.cos(starts[:, 2]), np.sin(starts[:, 2])
    rx = gears * (c * dx + s * dy)  # reverse: a forward word between the poses turned by pi
    ry = gears * (-s * dx + c * dy)
    rth = (gh - starts[:, 2] + math.pi) % TWO_PI - math.pi
    parts: list[tuple[np.ndarray, ...]] = []
    line = np.flatnonzero((np.abs(ry) < 1e-7) & (np.abs(rth) < 1e-9) & (rx > 1e-9))
    if len(line):  # the straight line, exactly
        z = np.zeros(len(line))
        parts.append((line, z, z, rx[line], z, z, -np.ones(len(line))))
    kk = 1.5 / kappa_max
    mt = params.max_turn
    grid = np.arange(-mt, mt + 1e-12, params.grid_step)
    nk, ns = len(starts), len(params.spiral_scales)
    # rows: (start k, scale pair q, winding m)
    sc = np.array(params.spiral_scales, float)
    K = np.repeat(np.arange(nk), ns * 3)
    Q = np.tile(np.repeat(np.arange(ns), 3), nk)
    M = np.tile(np.array([-1.0, 0.0, 1.0]), nk * ns)
    D = rth[K] + TWO_PI * M
    k1, k2 = kk * sc[Q, 0], kk * sc[Q, 1]
    RX, RY = rx[K], ry[K]
    # the tabulated residual on the whole grid (rows, grid), in blocks of rows: with the line's direction
    # u = (cos a1, sin a1), cross(u, q) = RY cos a1 - RX sin a1 - k1 G(a1) - k2 H(D - a1), where
    # G(a) = |a| (cos a S(a) - sin a C(a)) (exact on the grid) and H(a) = |a| S(a) (interpolated); the
    # last two terms depend on the row only through (D, scale pair), shared by the rows of prefixes
    # that end on one heading. Grid points where the second turn exceeds max_turn are left out.
    cosg, sing, gg = _grid_terms(mt, params.grid_step)
    ud, inv_d = np.unique(D, return_inverse=True)  # the distinct (D, scale pair) keys, in (D, Q) order
    uk, inv = np.unique(inv_d.ravel() * ns + Q, return_inverse=True)
    inv = inv.ravel()
    uq = uk % ns
    shared = (kk * sc[uq, 0])[:, None] * gg[None, :] + \
        (kk * sc[uq, 1])[:, None] * _h_table(ud[uk // ns][:, None] - grid[None, :])
    f_all, ir, ia = _brackets(RX, RY, cosg, sing, shared, inv)  # row-major: rows in order, then grid points
    # both grid points must keep the second turn within max_turn
    inside = (np.abs(D[ir] - grid[ia]) <= mt) & (np.abs(D[ir] - grid[ia + 1]) <= mt)
    ir, ia = ir[inside], ia[inside]
    if len(ir):
        lo, hi = grid[ia], grid[ia + 1]
        flo, fhi = f_all[0][inside], f_all[1][inside]
        dl, rxx, ryy, q1, q2 = D[ir], RX[ir], RY[ir], k1[ir], k2[ir]
        # linear interpolation of the tabulated residual, then secant steps on the exact one
        # (each root iterated until it has converged)
        x0 = np.where(fhi != flo, lo - flo * (hi - lo) / np.where(fhi != flo, fhi - flo, 1.0), 0.5 * (lo + hi))
        f0, d0 = _residual(x0, dl, rxx, ryy, q1, q2)
        x1 = np.clip(x0 + 1e-4, lo, hi)
        x1 = np.where(x1 == x0, x0 - 1e-4, x1)
        f1, d1 = _residual(x1, dl, rxx, ryy, q1, q2)
        act = np.flatnonzero(~(np.abs(f1) < 1e-10))
        for _ in range(8):
            if not len(act):
                break
            den = f1[act] - f0[act]
            x2 = np.where(den != 0, x1[act] - f1[act] * (x1[act] - x0[act]) / np.where(den != 0, den, 1.0),
                          x1[act])
            x2 = np.clip(x2, lo[act], hi[act])
            x0[act], f0[act], d0[act] = x1[act], f1[act], d1[act]
            x1[act] = x2
            f1[act], d1[act] = _residual(x2, dl[act], rxx[act], ryy[act], q1[act], q2[act])
            act = act[~(np.abs(f1[act]) < 1e-10)]
        pick = np.abs(f0) < np.abs(f1)
        a1 = np.where(pick, x0, x1)
        fres, d = np.where(pick, f0, f1), np.where(pick, d0, d1)
        ok = (np.abs(fres) < 1e-7) & (d > -1e-7)
        a1, a2 = a1[ok], dl[ok] - a1[ok]
        parts.append((K[ir][ok], a1, q1[ok] * np.abs(a1), np.maximum(d[ok], 0.0), a2, q2[ok] * np.abs(a2),
                      Q[ir][ok].astype(float)))
    if not parts:
        e = np.zeros(0)
        return SlsSolutions(np.zeros(0, int), e, e, e, e, e, np.zeros(0, int))
    cols = [np.concatenate([p[i] for p in parts]) for i in range(7)]
    return SlsSolutions(cols[0].astype(int), *cols[1:6], cols[6].astype(int))


def _canonical(word: tuple[Segment, ...]) -> tuple:
    """A word with consecutive straight segments of one gear merged, rounded: equal paths, equal keys."""
    out: list[list] = []
    for sg in word:
        if out and sg.alpha == 0.0 and out[-1][1] == 0.0 and out[-1][0] == sg.gear:
            out[-1][2] += sg.length
        else:
            out.append([sg.gear, sg.alpha, sg.length])
    return tuple((g, round(a, 6), round(ln, 4)) for g, a, ln in out)


@dataclass
class _Prefix:
    segments: tuple[Segment, ...]
    family: str
    exempt: int


class LocalPlanner:
    """Candidate words for one rig model, cached by the relative goal pose (see module doc)."""

    def __init__(self, model: RigModel, params: PlannerParams | None = None):
        self.model = model
        self.params = params or PlannerParams()
        #: candidate lists by relative pose; bounded, least recently used dropped first
        self._cache: collections.OrderedDict[tuple, dict[int, list[Candidate]]] = collections.OrderedDict()
        self._prefix_cache: dict[tuple, tuple] = {}

    @property
    def backout_min(self) -> float:
        """Shortest straight back-out (m) that clears the origin pile (plus the margin)."""
        return self.model.bit_to_front + self.model.pile_radius + self.params.margin

    def _prefixes(self, leave_hole: bool, tier: int) -> list[_Prefix]:
        p, m = self.params, self.model
        kk = 1.5 / m.max_curvature
        turns = [b for a in p.turn_angles for b in (a, -a)]
        if leave_hole:
            base = [_Prefix((Segment(-1, 0.0, self.backout_min + e),), "back", 1) for e in
                    (p.backout_extra if tier == 1 else p.turn_backout_extra)]
            first_gears = (-1, 1)
        else:
            base = [_Prefix((), "", 0)]
            first_gears = (1, -1)
        if tier == 1:
            out = list(base)
            tb = [_Prefix((Segment(-1, 0.0, self.backout_min + e),), "back", 1)
                  for e in p.turn_backout_extra] if leave_hole else base
            for b in tb:
                for g in first_gears:
                    for beta in turns:
                        out.append(_Prefix(b.segments + (Segment(g, beta, kk * abs(beta)),),
                                           (b.family + "+" if b.family else "") + "turn", b.exempt))
            return out
        depth = tier  # tier 2: two turns, tier 3: three turns
        turns = [b for a in p.multi_turn_angles for b in (a, -a)]
        out = []
        for b in base:
            for g in first_gears:
                words = [b.segments]
                for level in range(depth):
                    gg = g if level % 2 == 0 else -g
                    words = [w + (Segment(gg, beta, kk * abs(beta)),) for w in words for beta in turns]
                for w in words:
                    out.append(_Prefix(w, (b.family + "+" if b.family else "") + f"turn{depth}", b.exempt))
        return out

    def _prefix_data(self, leave_hole: bool, tier: int) -> tuple[list[_Prefix], np.ndarray, np.ndarray, np.ndarray]:
        """The prefixes of a tier with their end poses, durations (s) and last gears (the same for every goal)."""
        key = (leave_hole, tier)
        hit = self._prefix_cache.get(key)
        if hit is None:
            prefixes = self._prefixes(leave_hole, tier)
            hit = self._prefix_cache[key] = (
                prefixes, np.array([pth.end_pose(pf.segments) for pf in prefixes]),
                np.array([pth.duration(pf.segments, self.model) for pf in prefixes]),
                np.array([pf.segments[-1].gear if pf.segments else 0 for pf in prefixes]))
        return hit

    def _tier_list(self, goal: tuple[float, float, float], leave_hole: bool, tier: int) -> "_TierList":
        """The (cached) lazily built candidate list of one tier for a relative goal pose."""
        key = (round(goal[0], 4), round(goal[1], 4), round((goal[2] + math.pi) % TWO_PI - math.pi, 6), leave_hole)
        tiers = self._cache.get(key)
        if tiers is None:
            tiers = self._cache[key] = {}
            if len(self._cache) > self.params.cache_size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        if tier in tiers:
            return tiers[tier]
        lst = tiers[tier] = self.tier_lists([goal], leave_hole, tier)[0]
        return lst

    def tier_lists(self, goals, leave_hole: bool, tier: int) -> list["_TierList"]:
        """The candidate lists of one tier for many relative goal poses (not cached), their
        spiral-line-spiral words solved in one vectorised call: each list is the one :meth:`candidates`
        builds for its goal alone."""
        m, p = self.model, self.params
        prefixes, ends, pre_dur, pre_gear = self._prefix_data(leave_hole, tier)
        n, ng = len(prefixes), len(goals)
        row_pf = np.concatenate([np.arange(n), np.arange(n)])
        row_gear = np.concatenate([np.ones(n, int), -np.ones(n, int)])
        nr = len(row_pf)
        gl = np.repeat(np.asarray(goals, float).reshape(ng, 3), nr, axis=0)
        sol = solve_sls(np.tile(ends[row_pf], (ng, 1)), gl, np.tile(row_gear, ng), m.max_curvature, p)
        owner = sol.k // nr
        order = np.argsort(owner, kind="stable")  # per goal: its lines, then its roots, rows in order
        cut = np.searchsorted(owner[order], np.arange(ng + 1))
        out = []
        for gi in range(ng):
            sel = order[cut[gi]:cut[gi + 1]]
            sub = SlsSolutions(sol.k[sel] - gi * nr, sol.a1[sel], sol.l1[sel], sol.d[sel], sol.a2[sel],
                               sol.l2[sel], sol.q[sel])
            out.append(_TierList(self, prefixes, row_pf, row_gear, sub, pre_dur, pre_gear, ends))
        return out

    def candidates(self, goal: tuple[float, float, float], leave_hole: bool, tier: int = 1) -> list[Candidate]:
        """Candidate words of one tier from the origin to ``goal`` (local frame), fastest first.

        At most ``params.max_candidates`` are kept, and none slower than
        ``params.slack_factor`` times the fastest of the tier plus ``params.slack_s``.
        """
        return self._tier_list(goal, leave_hole, tier).all()

    def iter_candidates(self, goal: tuple[float, float, float], leave_hole: bool, tier: int, limit: int):
        """The first ``limit`` of :meth:`candidates`, in the same order, each built only when the caller
        gets to it (a caller that stops at the first clear one builds few)."""
        lst = self._tier_list(goal, leave_hole, tier)
        for i in range(limit):
            c = lst.get(i)
            if c is None:
                return
            yield c

    def retarget(self, cand: Candidate, goal: tuple[float, float, float]) -> Candidate | None:
        """The same family (prefix, gear, spiral scales, winding) as ``cand`` solved exactly for a nearby ``goal``.

        Used to answer a relative pose from the candidates of a rounded one; None when
        the family has no solution close to ``cand``'s (first turn within 0.35 rad).
        """
        m = self.model
        end = np.array([pth.end_pose(cand.prefix)])
        params = replace(self.params, spiral_scales=(cand.sls_scales,)) if cand.sls_scales else self.params
        sol = solve_sls(end, goal, np.array([cand.sls_gear]), m.max_curvature, params)
        if cand.sls_scales is None:
            ok = np.flatnonzero(sol.q < 0)
        else:
            ok = np.flatnonzero((sol.q >= 0) & (np.abs(sol.a1 + sol.a2 - cand.sls_delta) < 0.5))
        if len(ok) == 0:
            return None
        j = int(ok[np.argmin(np.abs(sol.a1[ok] - cand.sls_alpha1))])
        if abs(sol.a1[j] - cand.sls_alpha1) > 0.35:
            return None
        word = pth.clean(cand.prefix + sol.segments(j, cand.sls_gear))
        return replace(cand, segments=word, duration_s=pth.duration(word, m), length_m=pth.length(word),
                       cusps=pth.cusps(word), sls_alpha1=float(sol.a1[j]), sls_delta=float(sol.a1[j] + sol.a2[j]))

    def cache_size(self) -> int:
        return len(self._cache)


def _twins(dur: np.ndarray, dur_nogc: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    """Per solution: it may have the path of another one of the list. A word's duration is its vectorised
    one, ``dur`` (to far less than 1e-8 s), or ``dur_nogc`` (that one less the gear change between prefix and
    word) when its word has no length; one path has one duration, so a solution none of whose two values
    comes within ``tol`` of a value of another one has no twin (and needs no path signature)."""
    n = len(dur)
    vals = np.concatenate([dur, dur_nogc])
    owner = np.concatenate([np.arange(n), np.arange(n)])
    order = np.argsort(vals, kind="stable")
    v, o = vals[order], owner[order]
    close = (np.diff(v) < tol) & (o[1:] != o[:-1])
    twin = np.zeros(n, bool)
    twin[o[1:][close]] = True
    twin[o[:-1][close]] = True
    return twin


class _TierList:
    """The candidates of one tier for one goal, built in order of the vectorised durations as far as asked.

    ``all()`` is the list :meth:`LocalPlanner.candidates` always gave: candidates generated fastest first
    (durations rounded to 1e-6 s, forward gear first), duplicates of one path dropped, at most
    ``max_candidates`` and within the slack, then sorted by (duration rounded to 1e-6 s, cusps).
    ``get(i)`` builds only until the i-th of that list is certain: a candidate not built yet has a
    vectorised duration of at least the next one's, which is more than 2e-6 s above the i-th (the
    vectorised and the exact durations differ by far less than 1e-9 s), so it sorts after.
    """

    def __init__(self, planner: LocalPlanner, prefixes, row_pf, row_gear, sol: SlsSolutions, pre_dur, pre_gear,
                 ends: np.ndarray):
        self.planner, self.prefixes, self.sol = planner, prefixes, sol
        self.ends = ends  #: (P, 3) end poses of the prefixes
        self.screen = None  #: its :class:`~.screen.TierScreen`, made by the oracle when first needed
        self.built: list[Candidate] = []
        self.sorted: list[Candidate] = []  #: the built ones in the order of :meth:`all`
        self._keys: list[tuple[float, int]] = []  #: their sort keys (duration rounded to 1e-6 s, cusps)
        self.seen: set[tuple] = set()
        self.pos = 0
        self.done = not len(sol.k)
        if not self.done:
            m, p = planner.model, planner.params
            pk, gk = row_pf[sol.k], row_gear[sol.k]
            speed = np.where(gk > 0, m.max_speed, m.reverse_speed)
            dur_nogc = pre_dur[pk] + sol.length / speed
            dur = dur_nogc + np.where((pre_gear[pk] != 0) & (pre_gear[pk] != gk), m.gear_change_s, 0.0)
            self.rdur = np.round(dur, 6)
            self.order = np.lexsort((-gk, self.rdur))
            self.dur, self.pk, self.gk = dur, pk, gk
            self.limit = dur[self.order[0]] * p.slack_factor + p.slack_s
            # the same values as Python lists, read one at a time while building
            self._order = self.order.tolist()
            self._odur = dur[self.order].tolist()
            self._ordur = self.rdur[self.order].tolist()
            self._cols = [getattr(sol, f).tolist() for f in ("a1", "l1", "d", "a2", "l2")]
            self._twin = _twins(dur[self.order], dur_nogc[self.order]).tolist()

    def _build_one(self) -> None:
        """Generate the next candidate in order (or find that there is none)."""
        m, p, sol = self.planner.model, self.planner.params, self.sol
        while self.pos < len(self._order):
            if self._odur[self.pos] > self.limit or len(self.built) >= p.max_candidates:
                break
            j = self._order[self.pos]
            twin = self._twin[self.pos]
            self.pos += 1
            gear = int(self.gk[j])
            pf = self.prefixes[int(self.pk[j])]
            a1, l1, d, a2, l2 = (c[j] for c in self._cols)
            word = pth.clean(pf.segments + (Segment(gear, a1, l1), Segment(gear, 0.0, d), Segment(gear, a2, l2)))
            if twin:
                sig = _canonical(word)
                if sig in self.seen:  # one path found twice (a line, a root on a grid point, back-out lengths)
                    continue
                self.seen.add(sig)
            gname = "F" if gear > 0 else "R"
            fam = f"{pf.family}+sls-{gname}" if pf.family else f"sls-{gname}"
            qj = int(sol.q[j])
            duration, length, cusps = pth.measure(word, m)
            cand = Candidate(word, duration, length, cusps, fam, pf.exempt, pf.segments, gear,
                             p.spiral_scales[qj] if qj >= 0 else None, a1, float(sol.a1[j] + sol.a2[j]), j)
            self.built.append(cand)
            key = (round(duration, 6), cusps)
            at = bisect.bisect_right(self._keys, key)  # after equal keys: the order of a stable sort
            self._keys.insert(at, key)
            self.sorted.insert(at, cand)
            return
        self.done = True

    def get(self, i: int) -> Candidate | None:
        """The i-th candidate of :meth:`all` (None past its end), building no more than needed."""
        while not self.done:
            if len(self.sorted) > i and self.pos < len(self._order) and \
                    self._ordur[self.pos] > self._keys[i][0] + 2e-6:
                break
            self._build_one()
        return self.sorted[i] if i < len(self.sorted) else None

    def all(self) -> list[Candidate]:
        while not self.done:
            self._build_one()
        return self.sorted
