"""Stage 3, improvement: anytime large-neighbourhood search around the best verified plan.

Each step takes the incumbent (the best verified plan, as the routes it drove)
and frees one neighbourhood while everything outside it stays pinned:

- ``times``: no route variable free, only the times (CP-SAT re-times the routes
  with every pair of items that meet in space kept apart: the coordination as
  interval constraints, better than the greedy order of :mod:`.timing`);
- ``stretch``: a contiguous stretch of one rig's holes (order and headings);
- ``region``: a hole and its nearest holes, whoever drills them (allocation,
  order, headings);
- ``border``: the holes of two rigs nearest each other's work (allocation
  across their border);
Every third neighbourhood is re-optimised by CP-SAT; the others (and all of
them on benches over ``LNS_MAX_HOLES`` holes, where the model's size costs more
than it gives) by the routing stage: the neighbourhood's holes are taken out of
the incumbent's routes and the routing's local search inserts them again, with
the motions the realisation really drove as arc costs, then coordinated.

A CP-SAT step is one run of the lazy loop (:func:`.lazy.run_lazy`) with the
neighbourhood's pins: realise, verify, add cuts and detours, solve again; the
lazy cuts (from geometry, valid in every model) are kept from step to step.
Every candidate is realised by the oracle and verified; the best verified plan
(and a pool of the best distinct ones) is kept in :class:`Incumbent` and shown
as it improves. The neighbourhood size grows when steps finish early and
shrinks when they hit their budget.

Units: seconds.
"""
from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass, field, replace
from typing import Callable

from ..instance import Instance
from ..motion.api import MotionOracle
from ..realise import Realised, realise
from .arcs import Arcs
from .coordinate import Construction, construction_of, coordinate
from .headings import Steps, prefer_routed
from .lazy import run_lazy
from .route import Router
from .space import Space

STEP_S = 6.0  #: budget of one CP-SAT neighbourhood step (s), scaled with the bench size
SIZE0 = 8  #: holes freed by a neighbourhood at first
MAX_SIZE = 30  #: holes freed at most
CP_EVERY = 3  #: every this many neighbourhoods is re-optimised by CP-SAT, the others by the routing
LNS_MAX_HOLES = 160  #: larger benches improve by routing restarts and re-timing only (model build cost)


@dataclass
class Incumbent:
    """The best verified plan so far, the pool of the best distinct ones, the history, progress."""

    t0: float
    bound_s: float | None
    keep: int = 1
    progress: Callable[[dict], None] | None = None
    log: Callable[[str], None] | None = None
    best: Realised | None = None
    construction: Construction | None = None
    first_s: float | None = None
    improved_s: float | None = None
    history: list[tuple[float, float | None, float | None]] = field(default_factory=list)
    pool: list[Realised] = field(default_factory=list)
    iterations: int = 0
    stages: dict[str, int] = field(default_factory=dict)  #: improvements found per stage
    #: a verified plan the search holds aside (:meth:`show`): in the history and the progress, not ``best``
    shown: Realised | None = None
    shown_construction: Construction | None = None
    shown_stage: str = ""

    def offer(self, rz: Realised, stage: str, construction: Construction | None = None) -> bool:
        """Take a verified plan; True when it is the new best."""
        self._pool(rz)
        if self.best is not None and rz.plan.ttc_s >= self.best.plan.ttc_s - 1e-6:
            self.tick()
            return False
        self.best, self.construction = rz, construction
        self.stages[stage] = self.stages.get(stage, 0) + 1
        self._record(rz, stage)
        return True

    def show(self, rz: Realised, stage: str, construction: Construction | None = None) -> None:
        """A verified plan the search holds aside: the stages go on as if it had none (``best`` is not
        changed until :meth:`take_shown`), but the user has it at once: the history, the time to the
        first plan, the pool and the progress count it from now."""
        self._pool(rz)
        if self.shown is None or rz.plan.ttc_s < self.shown.plan.ttc_s - 1e-6:
            self.shown, self.shown_construction, self.shown_stage = rz, construction, stage
            self._record(rz, f"{stage}, held aside")

    def take_shown(self) -> bool:
        """Offer the plan held aside when there is no best or a worse one; whether there is a best."""
        if self.shown is not None and (self.best is None or self.shown.plan.ttc_s < self.best.plan.ttc_s - 1e-6):
            self.offer(self.shown, self.shown_stage, self.shown_construction)
            if self.log:
                self.log(f"{time.monotonic() - self.t0:6.1f} s  the plan held aside taken, TTC "
                         f"{self.shown.plan.ttc_s:.1f} s  [{self.shown_stage}]")
        return self.best is not None

    def ttc_s(self) -> float | None:
        """The TTC (s) of the best plan the user has: ``best`` or the one held aside."""
        got = [p.plan.ttc_s for p in (self.best, self.shown) if p is not None]
        return min(got) if got else None

    def _pool(self, rz: Realised) -> None:
        sig = _signature(rz)
        if all(_signature(p) != sig for p in self.pool):
            self.pool = sorted(self.pool + [rz], key=lambda p: p.plan.ttc_s)[:self.keep]

    def _record(self, rz: Realised, stage: str) -> None:
        """The history, first-plan time, log line and progress of a plan taken or held aside, when it
        improves on the best the user has."""
        now, ttc = time.monotonic() - self.t0, rz.plan.ttc_s
        if self.history and self.history[-1][1] is not None and ttc >= self.history[-1][1] - 1e-6:
            self.tick()  # the user has a better one already (held aside)
            return
        self.improved_s = now
        if self.first_s is None:
            self.first_s = now
        self.history.append((now, ttc, self.bound_s))
        if self.log:
            gap = "" if not self.bound_s else f", gap {100 * max(0.0, ttc - self.bound_s) / ttc:.1f} %"
            self.log(f"{now:6.1f} s  verified plan, TTC {ttc:.1f} s ({_hm(ttc)}){gap}  [{stage}]")
        self.tick()

    def tick(self) -> None:
        """Report the search state to ``progress``."""
        if self.progress is not None:
            self.progress({"stage": "search", "elapsed_s": time.monotonic() - self.t0,
                           "ttc_s": self.ttc_s(), "bound_s": self.bound_s, "improved_at_s": self.improved_s})


def _hm(s: float) -> str:
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"


def _signature(rz: Realised) -> tuple:
    """What makes two plans different: each rig's holes and headings in order."""
    return tuple((r, tuple((tr.dest.ref, tr.dest.heading) for tr in trs)) for r, trs in sorted(rz.transitions.items()))


def realise_checked(instance: Instance, oracle: MotionOracle, schedules, verify: Callable,
                    solver: str = "cp-sat") -> tuple[Realised, list]:
    """Schedules realised into a plan (paths from the oracle) and what is wrong with it: the
    realisation's failures, else the verifier's problems (empty: a verified plan)."""
    rz = realise(instance, oracle, schedules, solver={"name": solver, "status": "FEASIBLE"})
    return rz, rz.failures or verify(instance, rz.plan)


def improve(instance: Instance, oracle: MotionOracle, arcs: Arcs, space: Space, router: Router,
            inc: Incumbent, verify: Callable, deadline: float, *, workers: int = 2, seed: int = 0) -> None:
    """Run neighbourhood steps on ``inc`` until ``deadline`` (``time.monotonic()``) or the bound."""
    if inc.best is None:
        return
    rng = random.Random(seed)
    n = len(instance.targets)
    step_s = STEP_S * max(1.0, n / 80)
    size = SIZE0
    cuts: list = []
    kinds = ["stretch", "region", "border"]
    k = 0
    retimed: object = None
    while time.monotonic() < deadline - 1.0 and not _at_bound(inc):
        if inc.construction is None:
            inc.construction = construction_of(instance, arcs, inc.best.transitions)
        con = inc.construction
        left = deadline - time.monotonic()
        if retimed is not inc.best and n <= LNS_MAX_HOLES:  # a new incumbent: CP-SAT re-times it first
            retimed = inc.best
            cuts = _lns_step(instance, oracle, arcs, space, inc, verify, con, "times", None,
                             min(step_s, left - 0.5), cuts, workers, seed)
            continue
        k += 1
        kind = kinds[k % len(kinds)]
        by_cp = n <= LNS_MAX_HOLES and k % CP_EVERY == 0
        free = _neighbourhood(instance, con, kind, size if by_cp else 2 * size, rng)
        if not free:
            continue
        t = time.monotonic()
        before = inc.best
        if not by_cp:  # the routing's local search re-inserts the neighbourhood
            _routing_step(instance, oracle, arcs, space, router, inc, verify, deadline, seed + k, free,
                          "routing " + kind)
            continue
        cuts = _lns_step(instance, oracle, arcs, space, inc, verify, con, kind, free,
                         min(step_s, left - 0.5), cuts, workers, seed + k)
        took = time.monotonic() - t
        if inc.best is before and took < 0.5 * step_s:
            size = min(MAX_SIZE, size + 2, n)
        elif took >= 0.9 * step_s:
            size = max(4, size - 2)


def _at_bound(inc: Incumbent) -> bool:
    return inc.best is not None and inc.bound_s is not None and inc.best.plan.ttc_s <= inc.bound_s + 1e-6


def _lns_step(instance, oracle, arcs, space, inc: Incumbent, verify, con: Construction, kind: str,
              free: set[str] | None, budget: float, cuts: list, workers: int, seed: int) -> list:
    """One CP-SAT neighbourhood step from ``con`` with ``free`` holes free (None: only the times);
    a verified improvement goes to ``inc``; returns the lazy cuts known after it."""
    if budget <= 0.3:
        return cuts
    hint = con.hint(instance, arcs)
    pins = _pins(instance, arcs, con, free)
    inc.iterations += 1
    t = time.monotonic()
    out = run_lazy(instance, oracle, restricted(arcs, con, free), space, lower_bound_s=inc.bound_s, time_limit=budget,
                   workers=workers, seed=seed, verify=verify, log=None, hint=hint, t0=inc.t0,
                   stages=[(kind, pins)], cuts=cuts)
    if inc.log:
        got = "-" if out.best is None else f"{out.best.plan.ttc_s:.1f} s"
        inc.log(f"{time.monotonic() - inc.t0:6.1f} s  neighbourhood {kind} ({len(free) if free else 0} holes free): "
                f"{got} in {time.monotonic() - t:.1f} s, CP-SAT {[i.status for i in out.iterations]}")
    if out.best is not None:
        inc.offer(out.best, kind)
    else:
        inc.tick()
    return out.cuts


def restricted(arcs: Arcs, con: Construction, free: set[str] | None) -> Arcs:
    """``arcs`` with only the construction's own motion where neither end is free (the model of a
    neighbourhood stays small: every option outside it would be pinned to 0 anyway)."""
    used = {id(o) for opts in con.options.values() for o in opts} | \
        {id(o) for o in con.park.values() if o is not None}
    free = free or set()

    def keep(ref_a: str | None, ref_b: str | None, opts):
        if (ref_a in free) or (ref_b in free):
            return list(opts)
        return [o for o in opts if id(o) in used]
    hole = {g: {k: kept for k, v in t.items() if (kept := keep(k[0], k[1], v))} for g, t in arcs.hole.items()}
    start = {r: {j: kept for j, v in t.items() if (kept := keep(None, j, v))} for r, t in arcs.start.items()}
    park = {r: {i: kept for i, v in t.items() if (kept := keep(i, None, v))} for r, t in arcs.park.items()}
    return replace(arcs, hole=hole, start=start, park=park)


def _pins(instance: Instance, arcs: Arcs, con: Construction, free: set[str] | None) -> dict[str, int]:
    """The construction's model values outside ``free`` (None: its routes, headings and motions all
    pinned, only times free)."""
    hint = con.hint(instance, arcs)
    if free is None:
        return {k: v for k, v in hint.items() if k.startswith(("x_", "skip_")) or v == 1}
    from .model import PARK, START
    pins: dict[str, int] = {}
    for rig in instance.rigs:
        r, g = rig.id, arcs.group_of[rig.id]
        seq = con.sequences.get(r, [])
        for t in instance.targets:
            if t.id not in free and instance.may_drill(r, t.id):
                pins[f"skip_{r}_{t.id}"] = 0 if t.id in seq else 1
        nodes = [START, *seq, PARK]
        for a, b in zip(nodes[:-1], nodes[1:]):
            if a not in free and b not in free:
                pins[f"x_{r}_{a}_{b}"] = 1
        opts = con.options.get(r, [])
        for q, o in enumerate(opts):
            if o.dest.ref not in free and (not o.origin.is_hole or o.origin.ref not in free):
                pins[f"o_{r if q == 0 else g}_{o.name}"] = 1
                pins[f"h_{o.dest.ref}_{o.dest.heading}"] = 1
        park = con.park.get(r)
        if park is not None and seq and seq[-1] not in free:
            pins[f"o_{r}_{park.name}"] = 1
    return pins


def _neighbourhood(instance: Instance, con: Construction, kind: str, size: int, rng: random.Random) -> set[str]:
    """The holes a neighbourhood of ``kind`` frees (see module docstring)."""
    pos = {t.id: (t.x, t.y) for t in instance.targets}
    owner = {h: r for r, seq in con.sequences.items() for h in seq}
    busy = [r for r, seq in con.sequences.items() if seq]
    if not busy:
        return set()
    if kind == "stretch":
        seq = con.sequences[rng.choice(busy)]
        i = rng.randrange(max(1, len(seq) - size + 1))
        return set(seq[i:i + size])
    if kind == "region":
        c = pos[rng.choice(list(owner))]
        return set(sorted(owner, key=lambda h: math.dist(pos[h], c))[:size])
    # border: two rigs, the holes of each nearest the other's
    if len(busy) < 2:
        return set()
    a = rng.choice(busy)
    others = [r for r in busy if r != a]

    def gap(r: str) -> float:
        return min(math.dist(pos[h], pos[q]) for h in con.sequences[a] for q in con.sequences[r])
    b = min(others, key=gap)
    near_b = sorted(con.sequences[a], key=lambda h: min(math.dist(pos[h], pos[q]) for q in con.sequences[b]))
    near_a = sorted(con.sequences[b], key=lambda h: min(math.dist(pos[h], pos[q]) for q in con.sequences[a]))
    return set(near_b[:size // 2]) | set(near_a[:size - size // 2])


def _routing_step(instance, oracle, arcs, space, router: Router, inc: Incumbent, verify, deadline: float,
                  seed: int, free: set[str] | None = None, kind: str = "routing") -> None:
    """The routing stage again from the incumbent's routes (its driven motions as arc costs), the
    holes of ``free`` taken out and inserted again by the routing's local search; coordinated and
    verified; an improvement goes to ``inc``."""
    con = inc.construction
    for r, opts in con.options.items():
        g = arcs.group_of[r]
        for o in opts:
            if o.origin.is_hole:
                router.set_cost(g, o.origin.ref, o.dest.ref, o.transition.duration_s)
    left = deadline - time.monotonic()
    if left < 2.0:
        return
    t = time.monotonic()
    budget = min(left * 0.3, 1.0 + len(instance.targets) / 60)
    routes = router.solve(budget, initial=con.sequences, seed=seed, drop=free or frozenset())
    inc.iterations += 1
    if routes is None or time.monotonic() > deadline - 1.0:
        return
    if routes.sequences() == {r: list(s) for r, s in con.sequences.items()}:
        return
    size = len(instance.settings.heading_grid_deg())
    prefer = {r: prefer_routed(routes.headings(), size) for r in routes.visits}
    out = coordinate(instance, oracle, arcs, space, routes.sequences(), prefer,
                     deadline=min(deadline - 0.5, time.monotonic() + max(3.0, 0.2 * left)),
                     steps=Steps(arcs, oracle, reuse=True), asks=0.25, dp=True)
    got = "-"
    if isinstance(out, tuple):
        built, tm = out
        rz, problems = realise_checked(instance, oracle, tm.schedules, verify)
        if not problems:
            got = f"{rz.plan.ttc_s:.1f} s"
            inc.offer(rz, kind, built)
    if inc.log:
        inc.log(f"{time.monotonic() - inc.t0:6.1f} s  routing {kind} ({len(free) if free else 0} holes out): "
                f"{got} in {time.monotonic() - t:.1f} s")
    inc.tick()
