"""The transition tables of a bench: which arcs they hold and how they are built (a mixin of the oracle).

``TableBuilder.table(rig_id)`` builds every neighbour arc of the bench for the rig's model (shared by
the rigs of that model) plus the rig's start and park arcs, and persists it with ``store``. Hole-to-hole
queries whose relative pose recurs four times or more (regular grids) are answered together
(:meth:`Oracle._plan_group`); all the others are planned exactly, their candidate lists solved for many
queries in one vectorised call (:meth:`~.planner.LocalPlanner.tier_lists`) and their words screened
before sampling (:mod:`.screen`); with ``workers`` > 1 the exact queries and the start and park legs are
spread over that many forked processes (:meth:`TableBuilder._fan_out`). ``progress(done, total)`` is
told the queries answered.

``table_deadline`` (``time.monotonic()`` seconds, None: none) cuts the hole part short: its queries are
answered in rounds, the likeliest motions first (near holes at one heading, then near holes 45 deg
apart, farther holes at one heading, ...: :meth:`TableBuilder._round_of`), and no new round or chunk
starts after the deadline. A cut table holds the answered queries only (a restriction of
the bench: every motion in it is real); its ``stats["unanswered"]`` counts the rest. With ``cache_dir``
a cut hole part is kept with its answers (found and not found), and the next build resumes it.

Durations in seconds, lengths in metres.
"""
from __future__ import annotations

import collections
import math
import multiprocessing
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np

from ..instance import Pose, RigModel
from ..topology import near_pairs, neighbour_threshold
from .api import Endpoint, Transition, TransitionTable
from . import screen, store
from .spiral import unit_integrals

BATCH = 32  #: queries whose candidate lists are solved in one call
CHUNK = 4 * BATCH  #: queries a worker process answers per task (``workers`` > 1) at most
MIN_FAN_OUT = 64  #: ... and fewer queries than this are answered in the calling process

#: the oracle a forked worker process inherited (set while a pool of them runs): nothing is pickled
#: but the queries out and their memo entries back
_SHARED: "TableBuilder | None" = None


def _size(kind: str):
    """Queries in one item of a ``kind`` list (a group holds several)."""
    return len if kind == "groups" else (lambda q: 1)


def _answer(o: "TableBuilder", kind: str, model: RigModel, chunk: list) -> list:
    """Answer a chunk of table queries into ``o``'s memo; the (origin, dest, ...) queries it held.
    ``kind``: "holes" ([(origin, dest, goal)], planned exactly in one batch), "groups" ([[(origin, dest,
    goal)] of one relative pose]) or "legs" ([(origin, dest)], start and park legs)."""
    p = o.params
    if kind == "holes":
        o._plan_batch(model, chunk, p.table_max_tier, p.table_max_checks, p.table_exact_fallback)
    elif kind == "groups":
        for members in chunk:
            o._plan_group(model, members, p.table_max_tier, p.table_max_checks, p.table_exact_fallback)
        chunk = [q for members in chunk for q in members]
    else:  # legs, batched by the way they leave their origin and the world they are checked in
        by: dict[tuple, list] = collections.defaultdict(list)
        for a, b in chunk:
            by[(o.leaves_pile(a), id(o._world_from(model, a)))].append((a, b, o._relative(a, b)))
        for (leave, _), batch in by.items():
            o._plan_batch(model, batch, p.max_tier, p.max_checks, True, leave)
    return chunk


def _answer_chunk(job: tuple[str, str, list]) -> tuple[list, dict[str, int]]:
    """In a worker process: :func:`_answer` on the inherited oracle; the chunk's memo entries and the
    counters it added."""
    kind, model_name, chunk = job
    o = _SHARED
    model = o.instance.models[model_name]
    before = dict(o.counters)
    keys = [(model.name, q[0], q[1], frozenset()) for q in _answer(o, kind, model, chunk)]
    return [(k, o._memo[k]) for k in keys if k in o._memo], {k: o.counters[k] - before[k] for k in before}


class TableBuilder:
    """The table part of :class:`~.oracle.Oracle` (uses its planners, worlds and memo)."""

    # -- tables ----------------------------------------------------------------------------
    def neighbour_radius(self) -> float:
        """Neighbour radius (m) of the hole arcs: the parameter, else a multiple of the median spacing (computed
        once: the staging-pose search asks it for every hole-to-hole query that fails)."""
        if self._radius is None:
            self._radius = float(self.params.radius) if self.params.radius is not None else float(
                neighbour_threshold(np.array([(t.x, t.y) for t in self.instance.targets]), self.params.radius_factor))
        return self._radius

    def hole_arcs(self) -> list[tuple[str, str]]:
        """Ordered hole pairs (i, j) of the table: within the radius, and each hole's nearest ``min_arcs``."""
        ts = self.instance.targets
        if len(ts) < 2:
            return []
        xy = np.array([(t.x, t.y) for t in ts])
        pairs = set(near_pairs(xy, self.neighbour_radius(), self.params.min_arcs))
        pairs |= {(j, i) for i, j in pairs}
        return [(ts[i].id, ts[j].id) for i, j in sorted(pairs)]

    def _nearest_holes(self, pose: Pose, n: int) -> list[str]:
        ts = self.instance.targets
        d = np.array([math.hypot(t.x - pose.x, t.y - pose.y) for t in ts])
        return [ts[k].id for k in np.argsort(d, kind="stable")[:n]]

    def fan(self, rig_id: str, origin: Endpoint) -> list[Transition]:
        """The transitions of the table's arcs out of one endpoint (planned directly, no full table)."""
        model = self.model_of(rig_id)
        rig = self.instance.rig(rig_id)
        if origin.is_hole:
            dests = [j for i, j in self.hole_arcs() if i == origin.ref]
            eps = [e for j in dests for e in self.hole_endpoints(j)]
            if origin.ref in self._nearest_holes(rig.park, self.params.park_holes):
                eps.append(Endpoint.park(rig_id))
        else:
            eps = [e for t in self._nearest_holes(rig.start, self.params.start_holes) for e in self.hole_endpoints(t)]
            eps.append(Endpoint.park(rig_id))
        out = [self._plan(model, origin, e, frozenset(), self.params.table_max_tier, self.params.table_max_checks)
               for e in eps]
        return [t for t in out if t is not None]

    def table(self, rig_id: str) -> TransitionTable:
        """Transitions for the rig's model between neighbour holes, plus its start and park arcs.

        The hole part is built once per rig model (memory) and, with ``cache_dir``, read
        from / written to disk; before it, the start and park legs of every rig of that model
        (a plan needs them whatever the table deadline). ``stats`` tells the counts and whether the
        hole part came from a cache.
        """
        if rig_id in self._tables:
            return self._tables[rig_id]
        model = self.model_of(rig_id)
        t0 = time.perf_counter()
        self._done, self._total, self._told = 0, 0, time.perf_counter()
        short = 0
        if model.name not in self._hole_tables:
            self._rig_parts_of([r.id for r in self.instance.rigs if self.model_of(r.id).name == model.name])
            part = self._hole_part(model)
            short = int(part["stats"].get("unanswered", 0))  # (a cut part read from the cache is resumed)
        hole_part, rig_part = self._hole_tables[model.name], self._rig_part(rig_id)
        transitions = dict(hole_part["transitions"])
        transitions.update(rig_part["transitions"])
        stats = dict(hole_part["stats"])
        stats.update(rig_part["stats"])
        stats["wall_s"] = time.perf_counter() - t0
        if self._total:
            self._tell(0, final=True, short=short)
        table = TransitionTable(model.name, transitions, dict(hole_part["dwell"]), stats)
        self._tables[rig_id] = table
        return table

    def _hole_part(self, model: RigModel) -> dict:
        """The hole part of a model's table: read from the cache, resumed from a cut one there, or built
        (and written there); kept in memory."""
        part = store.load_hole_part(self, model) if self.cache_dir else None
        if part is not None and part["stats"].get("unanswered", 0) > 0:  # cut short by a deadline: resume
            self._resume(model, part)
            part = None
        from_disk = part is not None
        if part is None:
            part = self._build_hole_part(model)
            if self.cache_dir:
                store.save_hole_part(self, model, part)
        part["stats"]["hole_part_from_disk"] = float(from_disk)
        self._hole_tables[model.name] = part
        return part

    def _rig_part(self, rig_id: str) -> dict:
        """A rig's start and park legs (see :meth:`_rig_parts_of`)."""
        return self._rig_parts_of([rig_id])[rig_id]

    def _rig_parts_of(self, rig_ids: list[str]) -> dict[str, dict]:
        """The start and park legs of rigs of one model: each read from the cache or, those not there,
        built together (one fan-out) and written there; kept in memory."""
        todo = []
        for rid in rig_ids:
            if rid not in self._rig_parts:
                part = store.load_rig_part(self, rid) if self.cache_dir else None
                if part is None:
                    todo.append(rid)
                else:
                    self._rig_parts[rid] = part
        if todo:
            t0 = time.perf_counter()
            pairs = {rid: self._rig_pairs(rid) for rid in todo}
            self._total += sum(map(len, pairs.values()))
            self._answer_all(self.model_of(todo[0]), [("legs", [q for rid in todo for q in pairs[rid]])])
            for rid in todo:
                part = self._build_rig_part(rid, pairs[rid], t0)
                if self.cache_dir:
                    store.save_rig_part(self, rid, part)
                self._rig_parts[rid] = part
        return {rid: self._rig_parts[rid] for rid in rig_ids}

    def _build_hole_part(self, model: RigModel) -> dict:
        t0 = time.perf_counter()
        arcs = self.hole_arcs()
        eps = {t.id: [e for e in self.hole_endpoints(t.id) if self.endpoint_ok(e, model)]
               for t in self.instance.targets}
        # relative poses met four times or more (regular patterns) are planned exactly and cached;
        # the others (jitter) are answered from the rounded pose's candidates
        queries = [(a, b, self._relative(a, b)) for i, j in arcs for a in eps[i] for b in eps[j]]
        self._total += len(queries)
        rkeys = [self._relkey(goal, True) for _, _, goal in queries]
        counts = collections.Counter(rkeys)
        self._repeated |= {k for k, n in counts.items() if n >= 4}
        transitions: dict = {}
        tried = pruned = 0
        # queries of one repeated relative pose (regular patterns) are answered together (one world test
        # of each candidate for all their origins at once); all the others are planned exactly, in batches
        groups: dict[tuple, list] = collections.defaultdict(list)
        singles = []
        for q, k in zip(queries, rkeys):
            (groups[k] if k in self._repeated else singles).append(q)
        singles.sort(key=lambda q: self._relkey(q[2], True))  # near poses in one worker chunk (its caches)
        rank = self._round_of(arcs)
        rounds: dict[int, tuple[list, list]] = collections.defaultdict(lambda: ([], []))
        for g in groups.values():
            rounds[rank(g[0])][0].append(g)
        for q in singles:
            rounds[rank(q)][1].append(q)
        jobs = []  # the likeliest motions first (a deadline cuts the rest), one pool for every round
        for r in sorted(rounds):
            jobs += [("groups", rounds[r][0]), ("holes", rounds[r][1])]
        if not self._late():
            self._answer_all(model, jobs, stop=True)
        cut = self._late()
        unanswered, none = 0, []
        for i, j in arcs:
            found = []
            for a in eps[i]:
                for b in eps[j]:
                    tried += 1
                    if cut and (model.name, a, b, frozenset()) not in self._memo:
                        unanswered += 1
                        continue
                    tr = self._plan(model, a, b, frozenset(), self.params.table_max_tier,
                                    self.params.table_max_checks, self.params.table_exact_fallback)
                    if tr is not None:
                        found.append(tr)
                    elif cut:
                        none.append((a, b))
            if found:  # heading pairs far slower than the arc's best are left out of the table
                cap = min(t.duration_s for t in found) + self.params.table_slack_s
                for tr in found:
                    if tr.duration_s <= cap:
                        transitions[(tr.origin, tr.dest)] = tr
                    else:
                        pruned += 1
                        self._memo.pop((model.name, tr.origin, tr.dest, frozenset()), None)
        dwell = {e: self.dwell_touches(e, model) for es in eps.values() for e in es}
        # keep only the local paths some transition was made of (the others were rejected)
        self._local = {k: lp for k, lp in self._local.items() if lp.used}
        stats = {"arcs": float(len(arcs)), "pairs_tried": float(tried), "feasible": float(len(transitions)),
                 "pruned_slow": float(pruned), "unanswered": float(unanswered),
                 "build_s": time.perf_counter() - t0,
                 "endpoints": float(sum(len(v) for v in eps.values()))}
        return {"transitions": transitions, "dwell": dwell, "stats": stats, "none": none if unanswered else []}

    def _round_of(self, arcs: list[tuple[str, str]]) -> Callable[[tuple], int]:
        """The round of a hole-to-hole query (origin, dest, ...) of the table of ``arcs``: 2 x its heading
        change in grid steps, plus 3 when neither hole is among the other's ``min_arcs`` nearest. Rounds
        answer the motions plans use most first: of 573 moves in eight verified corpus plans (60 s each),
        55 % join near holes at one heading, 18 % near holes 45 deg apart, then 6 % farther holes at one
        heading, 5 % near holes 90 deg apart, 4 % farther holes 45 deg apart."""
        ts = self.instance.targets
        xy = np.array([(t.x, t.y) for t in ts])
        near = set(near_pairs(xy, 0.0, self.params.min_arcs)) if len(ts) > 1 else set()
        index = {t.id: k for k, t in enumerate(ts)}
        far = {(i, j) for i, j in arcs if (index[i], index[j]) not in near and (index[j], index[i]) not in near}
        n = len(self.grid)

        def rank(query: tuple) -> int:
            d = (query[1].heading - query[0].heading) % n
            return 2 * min(d, n - d) + 3 * ((query[0].ref, query[1].ref) in far)
        return rank

    def _late(self) -> bool:
        """Whether the table deadline has passed."""
        return self.table_deadline is not None and time.monotonic() >= self.table_deadline

    def _resume(self, model: RigModel, part: dict) -> None:
        """Put the answers of a cut hole part (read from the cache) into the memo, found and not found."""
        p = self.params
        tag = (p.table_max_tier, p.table_max_checks, p.table_exact_fallback)
        for (a, b), tr in part["transitions"].items():
            self._memo[(model.name, a, b, frozenset())] = (tr, *tag)
        for a, b in part["none"]:
            self._memo[(model.name, a, b, frozenset())] = (None, *tag)

    def unanswered(self) -> int:
        """Hole-to-hole queries the tables built so far left unanswered (cut by ``table_deadline``)."""
        return int(sum(part["stats"].get("unanswered", 0) for part in self._hole_tables.values()))

    def _rig_pairs(self, rig_id: str) -> list[tuple[Endpoint, Endpoint]]:
        """The start and park arcs of a rig: start to park, start to its nearest holes, nearest holes to park."""
        rig = self.instance.rig(rig_id)
        s, p = Endpoint.start(rig_id), Endpoint.park(rig_id)
        pairs: list[tuple[Endpoint, Endpoint]] = [(s, p)]
        for tid in self._nearest_holes(rig.start, self.params.start_holes):
            pairs += [(s, e) for e in self.hole_endpoints(tid)]
        for tid in self._nearest_holes(rig.park, self.params.park_holes):
            pairs += [(e, p) for e in self.hole_endpoints(tid)]
        return pairs

    def _build_rig_part(self, rig_id: str, pairs: list[tuple[Endpoint, Endpoint]], t0: float) -> dict:
        """A rig's part from its legs answered in the memo; ``rig_build_s``: since ``t0`` (the start of the
        build its legs shared with the other rigs of its model)."""
        model = self.model_of(rig_id)
        transitions = {}
        for a, b in pairs:  # answered: read from the memo
            tr = self._plan(model, a, b, frozenset(), self.params.max_tier)
            if tr is not None:
                transitions[(a, b)] = tr
        self._local = {k: lp for k, lp in self._local.items() if lp.used}
        return {"transitions": transitions,
                "stats": {"rig_pairs_tried": float(len(pairs)), "rig_feasible": float(len(transitions)),
                          "rig_build_s": time.perf_counter() - t0}}

    def _plan_batch(self, model: RigModel, queries: list[tuple[Endpoint, Endpoint, tuple]], max_tier: int,
                    max_checks: int, exact_fallback: bool, leave: bool = True) -> None:
        """Answer (into the memo) queries ``(origin, dest, relative goal)`` with no piles to avoid, each
        planned exactly as :meth:`_plan` plans a pose on the grid, but the candidate lists of a tier solved,
        screened and tested in the world for all the queries still unanswered at once. Every query of a
        batch leaves its origin the same way (``leave``: from a pile, in reverse) and is checked in one
        world (hole-to-hole queries; a rig's start and park legs)."""
        planner = self.planner(model)
        todo = [q for q in queries if (model.name, q[0], q[1], frozenset()) not in self._memo and q[0] != q[1]
                and self.endpoint_ok(q[0], model) and self.endpoint_ok(q[1], model)]
        self.counters["queries"] += len(todo)
        world = self._world_from(model, todo[0][0]) if todo else None
        for tier in range(1, max_tier + 1):
            if not todo:
                break
            lists = planner.tier_lists([goal for _, _, goal in todo], leave, tier)
            # every list's screen, and its world test at its origin, in one vectorised pass each
            screen.screen_lists(lists, model, self.params.step, model.pile_radius + self.params.margin, leave)
            origins = [(o.x, o.y, o.heading) for o in (self.pose(q[0]) for q in todo)]
            screen.world_blocked_screens([lst.screen for lst in lists], world, origins)
            left = []
            for (a, b, goal), lst in zip(todo, lists):
                ctx = (model, a, b, self.pose(a), self.pose(b), frozenset(), np.zeros(0, int),
                       tuple(e.ref for e in (a, b) if e.is_hole))
                tr = self._exact_tier(ctx, goal, lst, tier, max_checks, None)
                if tr is None:
                    left.append((a, b, goal))
                else:
                    self._memo[(model.name, a, b, frozenset())] = (tr, max_tier, max_checks, exact_fallback)
            todo = left
        for a, b, _ in todo:
            self._memo[(model.name, a, b, frozenset())] = (None, max_tier, max_checks, exact_fallback)

    def _answer_all(self, model: RigModel, jobs: list[tuple[str, list]], stop: bool = False) -> None:
        """Answer the queries of ``jobs`` ([(kind, queries)], see :func:`_answer`; in this order) into the
        memo, on worker processes when :meth:`_fan_out` takes them, else here: batches of ``BATCH`` exact
        queries or legs, one group at a time; ``progress`` told as they are answered. ``stop``: start
        nothing after the table deadline."""
        if self._fan_out(model, jobs, stop):
            return
        for kind, queries in jobs:
            step = 1 if kind == "groups" else BATCH
            for k in range(0, len(queries), step):
                if stop and self._late():
                    return
                chunk = queries[k:k + step]
                _answer(self, kind, model, chunk)
                self._tell(sum(map(_size(kind), chunk)))

    def _fan_out(self, model: RigModel, jobs: list[tuple[str, list]], stop: bool = False) -> bool:
        """Answer the queries of ``jobs`` (see :func:`_answer_chunk`) into the memo on ``self.workers``
        forked processes, in chunks of at most ``CHUNK`` (at least 4 per worker and job), all of them
        submitted at once in the jobs' order to one pool (no worker waits for the end of a job); False
        (nothing done) when there are too few, one worker, or no fork (another platform, or a daemon
        process such as a Dask worker). ``stop``: the chunks not started by the table deadline are dropped.

        Each query's answer depends on the query alone (the planner and the collision checks are
        deterministic and their caches are keyed by the pose), so the tables are those of a serial
        build. The standard library's process pool is used: the queries are small, the oracle is
        inherited at the fork instead of being sent."""
        global _SHARED
        total = sum(sum(map(_size(kind), qs)) for kind, qs in jobs)
        if self.workers < 2 or total < MIN_FAN_OUT or multiprocessing.current_process().daemon \
                or "fork" not in multiprocessing.get_all_start_methods():
            return False
        chunks: list[tuple[str, list, int]] = []  # (kind, items, queries in them)
        for kind, queries in jobs:
            size = _size(kind)
            cap = min(CHUNK, sum(map(size, queries)) / (4 * self.workers))
            part, n = [], 0
            for q in queries:
                if part and n >= cap:
                    chunks.append((kind, part, n))
                    part, n = [], 0
                part.append(q)
                n += size(q)
            if part:
                chunks.append((kind, part, n))
        unit_integrals(np.zeros(1))  # the spirals' expansion table built once here, not in every worker
        _SHARED = self
        try:
            with ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("fork")) as pool:
                futures = {pool.submit(_answer_chunk, (kind, model.name, c)): n for kind, c, n in chunks}
                for fut in as_completed(futures):
                    if stop and self._late():
                        for f in futures:
                            f.cancel()
                    if fut.cancelled():
                        continue
                    entries, counts = fut.result()
                    self._memo.update(entries)
                    for k, v in counts.items():
                        self.counters[k] = self.counters.get(k, 0) + v
                    self._tell(futures[fut])
        finally:
            _SHARED = None
        return True

    def _tell(self, n: int, final: bool = False, short: int = 0) -> None:
        """Count ``n`` queries done; tell ``progress`` when half a second has passed (or at the end:
        all done but the ``short`` left unanswered)."""
        self._done += n
        if self.progress is None:
            return
        now = time.perf_counter()
        if final or now - self._told >= 0.5:
            self._told = now
            self.progress(min(self._done, self._total) if not final else self._total - short, self._total)
