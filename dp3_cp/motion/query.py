"""One query of the oracle: the fastest clear motion of one word, tier by tier (a mixin of the oracle).

:meth:`Queries._plan` memoises every answer by (model, origin, destination, piles avoided);
:meth:`Queries._search` lists a tier's candidates (:class:`~.planner.LocalPlanner`), drops those its
screen rejects (:mod:`.screen`), samples the others and checks them exactly in the world
(:class:`~.world.CollisionWorld`), fastest first, the first clear one winning; :meth:`Queries._plan_group`
answers the table queries of one repeated relative pose together. The oracle (:mod:`.oracle`) gives the
poses, worlds, planners and memos these use.

Durations in seconds, lengths in metres, headings in radians.
"""
from __future__ import annotations

import collections
import math

import numpy as np

from ..instance import RigModel
from .api import Endpoint, Transition
from . import path as pth
from . import screen
from .lazy import LazyTransition, LocalPath, Placed, Word, to_world, wrap as _wrap
from .planner import Candidate

TWO_PI = 2.0 * math.pi
_NO_PATH = np.zeros((0, 5))  #: the path of a candidate rejected before sampling (origin pile)


class Queries:
    """The single-query part of :class:`~.oracle.Oracle` (uses its poses, worlds, planners and memos)."""

    def _plan(self, model: RigModel, origin: Endpoint, dest: Endpoint, avoid: frozenset[str],
              max_tier: int, max_checks: int | None = None, exact_fallback: bool = True) -> Transition | None:
        key = (model.name, origin, dest, avoid)
        hit = self._memo.get(key)
        # tiers are searched in order, so a transition found is the answer of every deeper query,
        # and a failure stands for the tiers it searched
        max_checks = max_checks or self.params.max_checks
        if hit is not None and (hit[0] is not None or (hit[1] >= max_tier and hit[2] >= max_checks
                                                       and hit[3] >= exact_fallback)):
            return hit[0]
        self.counters["queries"] += 1
        result = None
        if origin != dest and self.endpoint_ok(origin, model) and self.endpoint_ok(dest, model):
            result = self._search(model, origin, dest, avoid, max_tier, max_checks, exact_fallback)
        self._memo[key] = (result, max_tier, max_checks, exact_fallback)
        return result

    def _search(self, model: RigModel, origin: Endpoint, dest: Endpoint, avoid: frozenset[str],
                max_tier: int, max_checks: int, exact_fallback: bool = True) -> Transition | None:
        """Fastest clear candidate, tier by tier; None at once when the footprint on either end touches a pile
        avoided (every word begins and ends there).

        When a hole-to-hole relative pose is not on the ``relpose_step`` grid (jittered benches), the
        candidates of the rounded pose are tried first: each one whose sampling (placed at the
        origin) looks clear is re-solved exactly for the true pose (same prefix, gear, spiral
        scales and winding) and checked exactly. Only if none passes, and ``exact_fallback``,
        are the exact candidates of the true pose planned and checked.
        """
        if avoid and (self.dwell_touches(origin, model) | self.dwell_touches(dest, model)) & avoid:
            return None  # every word's first sample is the origin pose and its last the destination's
        o, g = self.pose(origin), self.pose(dest)
        c, s = math.cos(o.heading), math.sin(o.heading)
        dx, dy = g.x - o.x, g.y - o.y
        goal = (c * dx + s * dy, -s * dx + c * dy, _wrap(g.heading - o.heading))
        leave = self.leaves_pile(origin)
        world = self._world_from(model, origin)
        planner = self.planner(model)
        ctx = (model, origin, dest, o, g, avoid, np.array(sorted(world.index[a] for a in avoid if a in world.index),
                                                           dtype=int), tuple(e.ref for e in (origin, dest) if e.is_hole))
        q = self.params.relpose_step
        qgoal = (round(goal[0] / q) * q, round(goal[1] / q) * q, goal[2]) if q else goal
        # start and park poses are one of a kind: their motions are planned exactly (a rounded pose's
        # candidates would be shared with nothing)
        on_grid = math.hypot(qgoal[0] - goal[0], qgoal[1] - goal[1]) < 1e-4 or \
            self._relkey(goal, leave) in self._repeated or not (origin.is_hole and dest.is_hole)
        if not on_grid:
            qkey = (model.name, round(qgoal[0], 4), round(qgoal[1], 4), round(qgoal[2], 6), leave)
            for tier in range(1, max_tier + 1):
                # around piles: the prefixes that meet one (every word of theirs fails, see _exact_tier)
                lst = planner._tier_list(qgoal, leave, tier)
                met = self._prefixes_met(ctx, lst)
                for idx, cq in enumerate(planner.iter_candidates(qgoal, leave, tier, max_checks)):
                    if met is not None and met[lst.pk[cq.sol_index]]:  # (a re-solved candidate keeps its prefix)
                        continue
                    lpq = self._lru_get(self._predicted, (qkey, tier, idx))
                    if lpq is None:
                        lpq = self._lru_put(self._predicted, (qkey, tier, idx),
                                            self._sample_local(model, qgoal, leave, cq, self.params.step))
                    if not lpq.origin_clear:
                        continue
                    if not world.path_ok(to_world(lpq.path[::self.params.coarse_every], o, g)):
                        continue
                    rkey = (model.name, round(goal[0], 4), round(goal[1], 4), round(goal[2], 6), leave, tier, idx)
                    hit = self._lru_get(self._retargeted, rkey)
                    if hit is None:
                        cand = planner.retarget(cq, goal)
                        lp = None if cand is None else self._sample_local(model, goal, leave, cand,
                                                                          self.params.step)
                        hit = self._lru_put(self._retargeted, rkey, (cand, lp))
                    cand, lp = hit
                    if cand is None:
                        continue
                    tr = self._accept(ctx, lp, cand, full_prefilter=True, shared=False)
                    if tr is not None:
                        return tr
            if not exact_fallback:
                return None
            gkey = (model.name, round(goal[0], 4), round(goal[1], 4), round(goal[2], 6), leave, "exact")
        else:
            gkey = (model.name, round(goal[0], 4), round(goal[1], 4), round(goal[2], 6), leave)
        for tier in range(1, max_tier + 1):
            tr = self._exact_tier(ctx, goal, planner._tier_list(goal, leave, tier), tier, max_checks, gkey)
            if tr is not None:
                return tr
        return None

    def _exact_tier(self, ctx, goal, lst, tier: int, max_checks: int, gkey: tuple | None) -> Transition | None:
        """The first clear one of the first ``max_checks`` candidates of one tier list, or None. Words the
        screen rejects (:class:`~.screen.TierScreen`) are not sampled; the others are sampled (kept in the
        local cache under ``gkey``, or not kept when None: a pose met once) and checked exactly. Around
        piles, a word whose manoeuvre prefix already meets one of them is not sampled either (its sampled
        pile test fails on the prefix's samples, :meth:`~.screen.PrefixKeys.piles_met`)."""
        model, origin, o, avoid_idx = ctx[0], ctx[1], ctx[3], ctx[6]
        leave = self.leaves_pile(origin)
        scr = self._tier_screen(model, lst, leave)
        blocked = met = None
        for idx in range(max_checks):
            j = lst.index(idx)
            if j is None:
                return None
            if scr.origin[j]:
                continue
            if blocked is None:
                blocked = scr.world_blocked(self._world_from(model, origin), o.x, o.y, o.heading)
            if blocked[j]:
                continue
            if len(avoid_idx):
                if met is None:
                    met = self._prefixes_met(ctx, lst)
                if met[lst.pk[j]]:
                    continue
            cand = lst.get(idx)
            if gkey is None:
                lp = self._sample_local(model, goal, leave, cand, self.params.step, screened=bool(scr.has_tail[j]))
            else:
                lp = self._cached_local(model, gkey, goal, leave, tier, idx, cand, bool(scr.has_tail[j]))
            tr = self._accept(ctx, lp, cand, full_prefilter=True, shared=gkey is not None)
            if tr is not None:
                return tr
        return None

    def _prefixes_met(self, ctx, lst) -> np.ndarray | None:
        """Per manoeuvre prefix of tier list ``lst``: whether its samples meet a pile the query avoids
        (:meth:`~.screen.PrefixKeys.piles_met`; every word of such a prefix fails); None when it avoids none."""
        model, origin, o, avoid_idx = ctx[0], ctx[1], ctx[3], ctx[6]
        if not len(avoid_idx):
            return None
        pk = screen.prefix_keys(lst, model, self.params.step)
        # kept (least recently used dropped first): a search from one origin asks it of every destination
        key = (pk, model.name, origin, avoid_idx.tobytes())  # pk itself: kept alive, its identity not reused
        hit = self._lru_get(self._met, key)
        if hit is None:
            hit = self._lru_put(self._met, key, pk.piles_met(self._world_from(model, origin), o, avoid_idx))
        return hit

    def _tier_screen(self, model: RigModel, lst, leave: bool) -> screen.TierScreen:
        screen.screen_lists([lst], model, self.params.step, model.pile_radius + self.params.margin, leave)
        return lst.screen

    def _plan_group(self, model: RigModel, members: list[tuple[Endpoint, Endpoint, tuple]], max_tier: int,
                    max_checks: int, exact_fallback: bool) -> None:
        """Answer (into the memo) hole-to-hole queries ``(origin, dest, relative goal)`` that share one
        repeated relative pose, with no piles to avoid: the same answers as :meth:`_plan` one by one
        (candidates fastest first, tier by tier, the first clear one wins), but each candidate's
        sampling is placed at all still unanswered origins and tested in the world at once."""
        todo = [(a, b, goal) for a, b, goal in members
                if not self._memo.get((model.name, a, b, frozenset())) and a != b
                and self.endpoint_ok(a, model) and self.endpoint_ok(b, model)]
        if not todo:
            return
        world, planner = self.world(model), self.planner(model)
        goal0 = todo[0][2]
        gkey = (model.name, round(goal0[0], 4), round(goal0[1], 4), round(goal0[2], 6), True)
        poses = [(self.pose(a), self.pose(b)) for a, b, _ in todo]
        ox = np.array([o.x for o, _ in poses])
        oy = np.array([o.y for o, _ in poses])
        oh = np.array([o.heading for o, _ in poses])
        gx = np.array([g.x for _, g in poses])
        gy = np.array([g.y for _, g in poses])
        gh = np.array([g.heading for _, g in poses])
        c, s = np.cos(oh)[:, None], np.sin(oh)[:, None]
        rel = np.array([goal for _, _, goal in todo])  # each destination in its origin's frame
        excl = np.array([(world.index.get(a.ref, -1), world.index.get(b.ref, -1)) for a, b, _ in todo])
        left = np.arange(len(todo))
        self.counters["queries"] += len(todo)
        for tier in range(1, max_tier + 1):
            if not len(left):  # every member answered: the deeper tiers' candidates are not needed
                break
            lst = planner._tier_list(goal0, True, tier)
            scr = self._tier_screen(model, lst, True)
            for idx in range(max_checks):
                j = lst.index(idx)
                if j is None or not len(left):
                    break
                if scr.origin[j]:
                    continue
                sub = left[~scr.world_blocked_many(world, j, ox[left], oy[left], oh[left])]
                if not len(sub):
                    continue
                cand = lst.get(idx)
                lp = self._cached_local(model, gkey, goal0, True, tier, idx, cand, bool(scr.has_tail[j]))
                if not lp.origin_clear:
                    continue
                lx, ly, lh = lp.path[:, 1], lp.path[:, 2], lp.path[:, 3]
                cl, sl = c[sub], s[sub]
                x = ox[sub, None] + cl * lx - sl * ly  # the placements of _to_world, all at once
                y = oy[sub, None] + sl * lx + cl * ly
                h = oh[sub, None] + lh
                x[:, -1], y[:, -1] = gx[sub], gy[sub]
                h[:, -1] += (gh[sub] - h[:, -1] + math.pi) % TWO_PI - math.pi
                self.counters["checks"] += len(sub)
                ok = world.paths_ok_many(x, y, h, self.params.coarse_every)
                if not ok.any():
                    continue
                rows = sub[ok]
                touches = world.touched_many(lp.path, ox[rows], oy[rows], oh[rows], rel[rows], lp.reach,
                                             excl[rows])
                lp.used = True
                for k, tch in zip(rows.tolist(), touches):
                    a, b, _ = todo[k]
                    src = Placed(lp.word, *poses[k])
                    tr = LazyTransition.placed(a, b, cand.duration_s, cand.length_m, cand.cusps, src, tch,
                                               frozenset(), cand.family)
                    self._memo[(model.name, a, b, frozenset())] = (tr, max_tier, max_checks, exact_fallback)
                left = left[~np.isin(left, rows)]
        for k in left.tolist():
            a, b, _ = todo[k]
            self._memo[(model.name, a, b, frozenset())] = (None, max_tier, max_checks, exact_fallback)

    def _lru_get(self, cache: collections.OrderedDict, key):
        hit = cache.get(key)
        if hit is not None:
            cache.move_to_end(key)
        return hit

    def _lru_put(self, cache: collections.OrderedDict, key, value):
        cache[key] = value
        if len(cache) > self.params.retarget_cache:
            cache.popitem(last=False)
        return value

    @staticmethod
    def _relkey(goal, leave: bool) -> tuple:
        return (round(goal[0], 4), round(goal[1], 4), round(goal[2], 6), leave)

    def _relative(self, origin: Endpoint, dest: Endpoint) -> tuple[float, float, float]:
        o, g = self.pose(origin), self.pose(dest)
        c, s = math.cos(o.heading), math.sin(o.heading)
        dx, dy = g.x - o.x, g.y - o.y
        return (c * dx + s * dy, -s * dx + c * dy, _wrap(g.heading - o.heading))

    def _cached_local(self, model: RigModel, gkey: tuple, goal, leave: bool, tier: int, idx: int,
                      cand: Candidate, screened: bool = False) -> LocalPath:
        key = (gkey, tier, idx)
        lp = self._local.get(key)
        if lp is None:
            lp = self._local[key] = self._sample_local(model, goal, leave, cand, self.params.step, screened)
        return lp

    def _accept(self, ctx, lp: LocalPath, cand: Candidate, full_prefilter: bool,
                shared: bool = True) -> Transition | None:
        """The transition of a sampled candidate if it keeps clear of everything, else None."""
        model, origin, dest, o, g, avoid, avoid_idx, exclude = ctx
        if not lp.origin_clear:
            return None
        world = self._world_from(model, origin)
        # quick rejection on every k-th sample (exact poses), then the full test
        if full_prefilter and not world.path_ok(to_world(lp.path[::self.params.coarse_every], o, g)):
            return None
        self.counters["checks"] += 1
        wpath = to_world(lp.path, o, g)
        if len(avoid_idx):
            near = avoid_idx[np.hypot(world.tx[avoid_idx] - o.x, world.ty[avoid_idx] - o.y)
                             < lp.reach + world.touch_dist]
            if len(near) and world.meets_holes(wpath, near, self.params.coarse_every):
                return None
        if not world.path_ok(wpath[world.bits_unclear(wpath)]):
            return None
        touches = world.touched(wpath, lp.reach, exclude)
        lp.used = True
        # a shared sampling (a relative pose met again and again) serves every transition made of it;
        # a re-solved one is not kept: its path is sampled again if some caller reads it
        word = lp.word if shared else Word(model, self.params.step, cand.segments)
        src = Placed(word, o, g)
        return LazyTransition.placed(origin, dest, cand.duration_s, cand.length_m, cand.cusps, src, touches,
                                     avoid, cand.family)

    def _sample_local(self, model: RigModel, goal, leave: bool, cand: Candidate, step: float,
                      screened: bool = False) -> LocalPath:
        """A candidate sampled every ``step`` m in the origin's frame, with its reach and origin-pile test
        (``screened``: its quick origin-pile test was passed already)."""
        if leave and not screened and screen.origin_blocked(cand.segments, cand.exempt_segments, model,
                                                            model.pile_radius + self.params.margin, step):
            return LocalPath(_NO_PATH, 0.0, False, None)
        self.counters["local_paths"] += 1
        # sampled without snapping the end to the goal: the world placement snaps it (see _to_world),
        # and a word read back from a table file is sampled the same way
        path, seg_of = pth.sample(cand.segments, model, step)
        r_fp = math.hypot(max(model.bit_to_front, model.bit_to_rear) + self.params.margin,
                          model.width / 2 + self.params.margin)
        reach = float(np.hypot(path[:, 1], path[:, 2]).max() + r_fp)
        origin_clear = True
        if leave:
            after = seg_of >= cand.exempt_segments
            first = int(np.argmax(after)) if after.any() else len(path)
            rest = path[first:]
            if len(rest):
                d = screen.origin_pile_distance(rest[:, 1], rest[:, 2], rest[:, 3], model)
                origin_clear = bool(d.min() >= model.pile_radius + self.params.margin - 1e-9)
        return LocalPath(path, reach, origin_clear, Word(model, step, cand.segments, path))
