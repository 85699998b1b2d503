"""Closed-form candidate paths of cubic spirals and lines, in the origin's local frame.

The planner works in the frame of the origin pose (bit at (0, 0), heading 0)
and lists every candidate word it finds to the goal pose, fastest first; the
collision world then picks the first one that is clear (see ``oracle.py``).
Its answer depends only on the relative pose, so it is cached by it.

The core solver connects two poses by **spiral - line - spiral** in one gear
(:mod:`.sls`: a 1-D root search on the first turn, vectorised over many start poses).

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

import numpy as np

from ..instance import RigModel
from . import path as pth
from .path import Segment
from .sls import SlsSolutions, solve_sls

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
    tally: pth.Tally = pth.NO_TALLY  #: what :func:`.path.measure` has summed at its end (set with its data)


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
            for pf in prefixes:
                pf.tally = pth.tally_of(pf.segments, self.model)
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
        by = np.argsort(owner, kind="stable")  # per goal: its lines, then its roots, rows in order
        own = owner[by]
        cut = np.searchsorted(own, np.arange(ng + 1))
        allsol = SlsSolutions(sol.k[by] - own * nr, *(getattr(sol, f)[by] for f in ("a1", "l1", "d", "a2", "l2", "q")))
        # the ordering arrays of every goal's list at once (each goal's rows stay together and in order)
        pk, gk = row_pf[allsol.k], row_gear[allsol.k]
        speed = np.where(gk > 0, m.max_speed, m.reverse_speed)
        dur_nogc = pre_dur[pk] + allsol.length / speed
        dur = dur_nogc + np.where((pre_gear[pk] != 0) & (pre_gear[pk] != gk), m.gear_change_s, 0.0)
        rdur = np.round(dur, 6)
        order = np.lexsort((-gk, rdur, own))  # per goal: fastest first, forward gear first
        twin = _twins(dur[order], dur_nogc[order], own[order]).tolist()
        odur, ordur = dur[order].tolist(), rdur[order].tolist()
        local = (order - cut[own[order]]).tolist()  # each goal's rows numbered from 0
        pkl, gkl = pk.tolist(), gk.tolist()
        cols = [getattr(allsol, f).tolist() for f in ("a1", "l1", "d", "a2", "l2")]
        out = []
        for gi in range(ng):
            a, b = int(cut[gi]), int(cut[gi + 1])
            sub = SlsSolutions(*(getattr(allsol, f)[a:b] for f in ("k", "a1", "l1", "d", "a2", "l2", "q")))
            ordering = _Ordering(local[a:b], odur[a:b], ordur[a:b], twin[a:b], pkl[a:b], gkl[a:b],
                                 [c[a:b] for c in cols], odur[a] * p.slack_factor + p.slack_s if b > a else 0.0)
            out.append(_TierList(self, prefixes, sub, pk[a:b], gk[a:b], ends, ordering))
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


def _twins(dur: np.ndarray, dur_nogc: np.ndarray, group: np.ndarray | None = None, tol: float = 1e-7) -> np.ndarray:
    """Per solution: it may have the path of another one of its list. A word's duration is its vectorised
    one, ``dur`` (to far less than 1e-8 s), or ``dur_nogc`` (that one less the gear change between prefix and
    word) when its word has no length; one path has one duration, so a solution none of whose two values
    comes within ``tol`` of a value of another one of the same ``group`` (its list; None: one list) has no
    twin (and needs no path signature)."""
    n = len(dur)
    vals = np.concatenate([dur, dur_nogc])
    owner = np.concatenate([np.arange(n), np.arange(n)])
    grp = np.zeros(2 * n, int) if group is None else np.concatenate([group, group])
    order = np.lexsort((vals, grp))
    v, o, g = vals[order], owner[order], grp[order]
    close = (np.diff(v) < tol) & (o[1:] != o[:-1]) & (g[1:] == g[:-1])
    twin = np.zeros(n, bool)
    twin[o[1:][close]] = True
    twin[o[:-1][close]] = True
    return twin


@dataclass
class _Ordering:
    """What a tier list reads one at a time while it generates, as Python lists: its rows in generation
    order, their vectorised durations (s; exact, rounded to 1e-6 s), whether each may have a twin
    (:func:`_twins`); per row its prefix, gear and turns (a1, l1, d, a2, l2); the slowest duration kept (s)."""

    order: list[int]
    odur: list[float]
    ordur: list[float]
    twin: list[bool]
    pk: list[int]
    gk: list[int]
    cols: list[list[float]]
    limit: float


class _TierList:
    """The candidates of one tier for one goal, generated in order of the vectorised durations as far as asked.

    ``all()`` is the list :meth:`LocalPlanner.candidates` always gave: candidates generated fastest first
    (durations rounded to 1e-6 s, forward gear first), duplicates of one path dropped, at most
    ``max_candidates`` and within the slack, then sorted by (duration rounded to 1e-6 s, cusps).
    ``index(i)`` generates only until the i-th of that list is certain: a candidate not generated yet has a
    vectorised duration of at least the next one's, which is more than 2e-6 s above the i-th (the
    vectorised and the exact durations differ by far less than 1e-9 s), so it sorts after. Generating a
    candidate sums its exact duration and cusps (:func:`.path.tally`, the sums of :func:`.path.measure`)
    without making its word; ``get(i)`` makes the i-th :class:`Candidate` when a caller reads it (the
    oracle reads only those its screen passes).
    """

    def __init__(self, planner: LocalPlanner, prefixes, sol: SlsSolutions, pk: np.ndarray, gk: np.ndarray,
                 ends: np.ndarray, ordering: _Ordering):
        """A list of the solutions ``sol`` (their prefixes ``pk`` and gears ``gk``) in the ``ordering`` that
        :meth:`LocalPlanner.tier_lists` computes for a batch of goals at once."""
        self.planner, self.prefixes, self.sol = planner, prefixes, sol
        self.pk, self.gk = pk, gk  #: per solution: its prefix and gear (read by the screens)
        self.ends = ends  #: (P, 3) end poses of the prefixes
        self.screen = None  #: its :class:`~.screen.TierScreen`, made by the oracle when first needed
        self.built: list[int] = []  #: the solution rows generated (duplicates dropped), in order
        self.sorted: list[int] = []  #: the same rows in the order of :meth:`all`
        self._keys: list[tuple[float, int]] = []  #: their sort keys (duration rounded to 1e-6 s, cusps)
        self._made: dict[int, Candidate] = {}  #: the candidates made, by row
        self._tallies: dict[int, pth.Tally] = {}  #: the rows' sums
        self.seen: set[tuple] = set()
        self.pos = 0
        self.done = not len(sol.k)
        o = ordering
        self._order, self._odur, self._ordur, self._twin = o.order, o.odur, o.ordur, o.twin
        self._pk, self._gk, self._cols, self.limit = o.pk, o.gk, o.cols, o.limit

    def _word(self, j: int) -> tuple[Segment, ...]:
        gear = self._gk[j]
        a1, l1, d, a2, l2 = (c[j] for c in self._cols)
        return pth.clean(self.prefixes[self._pk[j]].segments +
                         (Segment(gear, a1, l1), Segment(gear, 0.0, d), Segment(gear, a2, l2)))

    def _build_one(self) -> None:
        """Generate the next candidate in order (or find that there is none)."""
        m, p = self.planner.model, self.planner.params
        while self.pos < len(self._order):
            if self._odur[self.pos] > self.limit or len(self.built) >= p.max_candidates:
                break
            j = self._order[self.pos]
            twin = self._twin[self.pos]
            self.pos += 1
            if twin:
                sig = _canonical(self._word(j))
                if sig in self.seen:  # one path found twice (a line, a root on a grid point, back-out lengths)
                    continue
                self.seen.add(sig)
            _, l1, d, _, l2 = (c[j] for c in self._cols)
            tally = self._tallies[j] = pth.tally(self.prefixes[self._pk[j]].tally, self._gk[j], (l1, d, l2), m)
            duration, _, cusps = pth.measured(tally, m)
            self.built.append(j)
            key = (round(duration, 6), cusps)
            at = bisect.bisect_right(self._keys, key)  # after equal keys: the order of a stable sort
            self._keys.insert(at, key)
            self.sorted.insert(at, j)
            return
        self.done = True

    def index(self, i: int) -> int | None:
        """The solution row of the i-th candidate of :meth:`all` (None past its end), generating no more
        than needed and making no candidate."""
        while not self.done:
            if len(self.sorted) > i and self.pos < len(self._order) and \
                    self._ordur[self.pos] > self._keys[i][0] + 2e-6:
                break
            self._build_one()
        return self.sorted[i] if i < len(self.sorted) else None

    def get(self, i: int) -> Candidate | None:
        """The i-th candidate of :meth:`all` (None past its end)."""
        j = self.index(i)
        return None if j is None else self._make(j)

    def _make(self, j: int) -> Candidate:
        cand = self._made.get(j)
        if cand is None:
            m, p, sol = self.planner.model, self.planner.params, self.sol
            gear, pf = self._gk[j], self.prefixes[self._pk[j]]
            duration, length, cusps = pth.measured(self._tallies[j], m)
            gname = "F" if gear > 0 else "R"
            qj = int(sol.q[j])
            cand = self._made[j] = Candidate(
                self._word(j), duration, length, cusps, f"{pf.family}+sls-{gname}" if pf.family else f"sls-{gname}",
                pf.exempt, pf.segments, gear, p.spiral_scales[qj] if qj >= 0 else None, self._cols[0][j],
                float(sol.a1[j] + sol.a2[j]), j)
        return cand

    def all(self) -> list[Candidate]:
        while not self.done:
            self._build_one()
        return [self._make(j) for j in self.sorted]
