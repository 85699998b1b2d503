"""``dp3 bench stn``: time per 1 Hz execution tick of the incremental STN, against
the all-pairs reference in the same run.

The network is plan-shaped: per rig a chain of intervals (motion pieces, then
level, drill, de-level on each hole; minimum durations ``[d, inf)``) plus
precedences between rigs. It is either synthetic (``--points``, ``--rigs``;
durations from the rig model's data) or built from a real plan (``--plan PLAN
INSTANCE``, through :func:`dp3_cp.execute.plan_stn.build_plan_stn`).

Execution is simulated at 1 Hz: a point happens at the first tick at which the
previous point of its rig happened at least its actual duration ago (the
minimum times ``1 + noise * U(0, 1)``, seeded), every point it is constrained
to follow has happened, and its earliest time has come. Each tick posts what
happened (``happened``: the point fixed at the tick) and, for each rig's next
pending point, that it has not happened yet (``not_before``: lower bound at the
next tick). The time of all STN posts of a tick is one *update*; times are CPU times of
this process (the wall time, which other jobs on a shared host inflate, is
printed beside).

Baselines on the same network and the same posts: the all-pairs matrix
updated in O(n^2) per posted edge (:class:`dp3_cp.stn.reference.APSPNetwork`,
the approach of the paper's framework) over the first ``--ref-ticks`` ticks
with posts, and Floyd-Warshall from scratch per tick, timed on
``--fw-steps`` of its n iterations and extrapolated (a full run takes minutes at
5000 points). The earliest times of both are compared at the end.
"""
from __future__ import annotations

import argparse
import os
import random
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..instance import RigModel, load_instance, load_rig_model, models_search_path
from ..stn import INF, ORIGIN, STN
from ..stn.reference import APSPNetwork, floyd_warshall_step
from ..cli.common import help_text

MOTION_PIECES = (3, 7)  #: synthetic: motion pieces per move, inclusive range
PIECE_M = (2.0, 4.0)  #: synthetic: length of a motion piece (m)
DEPTH_M = (12.0, 18.0)  #: synthetic: hole depth (m)


@dataclass
class BenchNetwork:
    """A plan-shaped STN: per rig its points in chain order (origin excluded)."""

    stn: STN
    chains: dict[str, list[int]]
    min_s: dict[int, float]  #: point -> minimum time since the previous point of its chain (s)
    ttc_point: int
    description: str


def synthetic_network(points: int, rigs: int, model: RigModel, seed: int) -> BenchNetwork:
    """A network of about ``points`` points shaped like a plan of ``rigs`` rigs (see the module docstring).

    Per hole: a move of 3-7 pieces (2-4 m each at the model's speed), level,
    drill (12-18 m at the model's drill rate), de-level; two points per interval.
    Between rigs, per hole about one coordination precedence (a motion piece of
    one rig ends before a later-starting motion piece of another) and one pile
    precedence (a motion piece ends before a later drilling of another rig
    ends), always from earlier to later in the rigs' independent nominal
    schedules, so the network is consistent.
    """
    rng = random.Random(seed)
    per_hole = 2 * (sum(MOTION_PIECES) / 2 + 3)
    holes = max(rigs, round(points / per_hole))
    stn = STN()
    chains: dict[str, list[int]] = {}
    min_s: dict[int, float] = {}
    intervals: list[tuple[float, str, str, int, int]] = []  # (nominal start, kind, rig, start pt, end pt)
    for r in range(rigs):
        rig = f"R{r + 1}"
        chain: list[int] = []
        t_nom = 0.0
        n_holes = holes // rigs + (1 if r < holes % rigs else 0)

        def interval(kind: str, name: str, d: float) -> None:
            nonlocal t_nom
            s = stn.add_point(f"{name}.start")
            e = stn.add_point(f"{name}.end")
            if chain:
                stn.add_constraint(chain[-1], s, 0.0, INF, label=f"{name} after previous")
            stn.add_constraint(s, e, d, INF, label=f"{name} >= {d:.1f} s")
            min_s[s], min_s[e] = 0.0, d
            intervals.append((t_nom, kind, rig, s, e))
            t_nom += d
            chain.extend((s, e))

        for h in range(n_holes + 1):  # the last move goes to park
            for j in range(rng.randint(*MOTION_PIECES)):
                interval("move", f"{rig}.move{h}.piece{j}", rng.uniform(*PIECE_M) / model.max_speed)
            if h == n_holes:
                break
            interval("level", f"{rig}.hole{h}.level", model.level_s)
            interval("drill", f"{rig}.hole{h}.drill", rng.uniform(*DEPTH_M) / model.drill_rate * 60.0)
            interval("delevel", f"{rig}.hole{h}.delevel", model.delevel_s)
        chains[rig] = chain
    intervals.sort()
    starts = [iv[0] for iv in intervals]
    moves = [iv for iv in intervals if iv[1] == "move"]
    n_cross = 0
    for _ in range(2 * holes):
        t0, _, rig, _, end = rng.choice(moves)
        want = "move" if rng.random() < 0.5 else "drill"
        lo = int(np.searchsorted(starts, t0, side="right"))
        hi = int(np.searchsorted(starts, t0 + 300.0, side="right"))
        cands = [iv for iv in intervals[lo:hi] if iv[1] == want and iv[2] != rig]
        if not cands:
            continue
        _, _, other, s2, e2 = rng.choice(cands)
        if want == "move":
            stn.add_constraint(end, s2, 0.0, INF, label=f"{stn.name(end)} before {stn.name(s2)}")
        else:
            stn.add_constraint(end, e2, 0.0, INF, label=f"{stn.name(end)} before pile {stn.name(e2)}")
        n_cross += 1
    ttc = stn.add_point("ttc")
    for rig, chain in chains.items():
        stn.add_constraint(chain[-1], ttc, 0.0, INF, label=f"ttc after {rig}")
    desc = (f"synthetic: {rigs} rigs, {holes} holes, {len(intervals)} intervals, "
            f"{n_cross} cross-rig precedences (seed {seed})")
    return BenchNetwork(stn, chains, min_s, ttc, desc)


def plan_network(plan_file: str, instance_file: str) -> BenchNetwork:
    """The network of a real plan, from :func:`dp3_cp.execute.plan_stn.build_plan_stn`."""
    from ..plan import load_plan_for
    try:
        from ..execute.plan_stn import build_plan_stn
    except ImportError as exc:  # the executive's module is not there
        raise InputError(f"--plan needs dp3_cp.execute.plan_stn ({exc})") from None
    instance = load_instance(instance_file)
    plan = load_plan_for(instance, plan_file)
    pstn = build_plan_stn(instance, plan)
    chains = {r: tl.points[1:] for r, tl in pstn.rigs.items()}
    min_s = {tl.points[k + 1]: tl.intervals[k].min_s for tl in pstn.rigs.values()
             for k in range(len(tl.points) - 1)}
    desc = (f"plan {Path(plan_file).name} of {instance.name}: {len(chains)} rigs, "
            f"{len(plan.drill_legs())} holes, {pstn.stats.get('precedences', 0)} cross-rig precedences, "
            f"plan TTC {plan.ttc_s:.0f} s")
    return BenchNetwork(pstn.stn, chains, min_s, pstn.ttc_point, desc)


@dataclass
class TickRecord:
    """The STN posts of one tick: (point, lb, ub) windows (``ub`` None: kept), and their CPU and wall time (s)."""

    tick: int
    posts: list[tuple[int, float, float | None]]
    seconds: float
    wall: float
    changes: int  #: earliest/latest values the STN changed


def simulate(net: BenchNetwork, ticks: int, noise: float, seed: int, *, batched: bool = True
             ) -> tuple[int, list[TickRecord]]:
    """Run up to ``ticks`` ticks of 1 Hz execution on ``net.stn`` (in place).

    Returns the number of ticks run and the records of the ticks that posted
    something. A point is ready at tick ``now`` when its rig's previous point
    happened at least its actual duration ago, every point it follows happened
    (with their lower bounds met by ``now``) and its earliest time is at most
    ``now``. ``batched``: a tick's posts go in one :meth:`STN.post_windows`,
    else one call per post.
    """
    rng = random.Random(seed + 1)
    stn = net.stn
    actual = {p: d * (1.0 + noise * rng.random()) for p, d in net.min_s.items()}
    preds: dict[int, list[tuple[int, float]]] = {}
    for _, c in stn.constraints():
        if c.a != ORIGIN and c.lb > -INF:
            preds.setdefault(c.b, []).append((c.a, c.lb))
    happened: dict[int, float] = {}
    nxt = {rig: 0 for rig in net.chains}
    records: list[TickRecord] = []
    clock, wall = time.process_time, time.perf_counter
    t = 0
    for t in range(ticks):
        now = float(t)
        posts: list[tuple[int, float, float | None]] = []
        for rig, chain in net.chains.items():
            k = nxt[rig]
            while k < len(chain):
                p = chain[k]
                prev_t = happened[chain[k - 1]] if k else 0.0
                ready = (now >= prev_t + actual[p] - 1e-9 and stn.earliest(p) <= now + 1e-9
                         and all(q in happened and happened[q] + lb <= now + 1e-9 for q, lb in preds.get(p, ())))
                if ready:
                    posts.append((p, now, now))
                    happened[p] = now
                    k += 1
                    continue
                if stn.earliest(p) < now + 1.0:
                    posts.append((p, now + 1.0, None))
                break
            nxt[rig] = k
        if posts:
            t0, w0 = clock(), wall()
            changes = 0
            if batched:
                stn.post_windows(posts)
                changes = stn.last_changes
            else:
                for p, lb, ub in posts:
                    if ub is None:
                        stn.not_before(p, lb)
                    else:
                        stn.happened(p, lb)
                    changes += stn.last_changes
            records.append(TickRecord(t, posts, clock() - t0, wall() - w0, changes))
        if all(nxt[r] == len(c) for r, c in net.chains.items()):
            break
    return t + 1, records


def _ms(x: float) -> str:
    return f"{x * 1e3:.3f} ms"


def run(args: argparse.Namespace) -> int:
    if args.plan:
        net = plan_network(args.plan[0], args.plan[1])
    else:
        if args.points < 20 or args.rigs < 1:
            raise InputError("--points: expected at least 20, --rigs at least 1")
        model = _load_model(args.model)
        net = synthetic_network(args.points, args.rigs, model, args.seed)
    stn = net.stn
    n = stn.n_points
    print(f"network: {net.description}")
    print(f"  {n} time points, {stn.n_constraints} constraints ({n - 1} of them point windows)")
    ttc0 = stn.earliest(net.ttc_point)

    ref = None
    if args.ref_ticks > 0:
        t0 = time.perf_counter()
        ref = APSPNetwork(stn)
        print(f"  all-pairs reference set up in {time.perf_counter() - t0:.1f} s "
              f"({ref.d.nbytes / 1e6:.0f} MB matrix)")
    base = stn.copy() if ref is not None else None

    n_ticks, records = simulate(net, args.ticks, args.noise, args.seed, batched=not args.one_by_one)
    if not records:
        print("no tick posted anything")
        return 0
    sec = np.array([r.seconds for r in records])
    n_posts = sum(len(r.posts) for r in records)
    print(f"simulated {n_ticks} ticks at 1 Hz (noise {args.noise:g}): {len(records)} ticks with posts, "
          f"{n_posts} posts; TTC estimate {ttc0:.0f} s at the start, {stn.earliest(net.ttc_point):.0f} s now")
    med, p90, p99 = (float(x) for x in np.percentile(sec, [50, 90, 99]))
    how = "posts one by one" if args.one_by_one else "one post_windows per tick"
    walls = np.array([r.wall for r in records])
    print(f"incremental STN, CPU time per tick update ({how}): median {_ms(med)}, p90 {_ms(p90)}, "
          f"p99 {_ms(p99)}, max {_ms(float(sec.max()))}  (goal <= 5 ms median: {'met' if med <= 5e-3 else 'NOT met'})")
    print(f"  wall time per tick update: median {_ms(float(np.median(walls)))}, "
          f"p99 {_ms(float(np.percentile(walls, 99)))} (host load {os.getloadavg()[0]:.1f})")
    ch = np.array([r.changes for r in records])
    print(f"  values changed per tick update: median {np.median(ch):.0f}, p90 {np.percentile(ch, 90):.0f}, "
          f"max {ch.max()} (of {2 * n} earliest and latest times)")

    if ref is not None and base is not None:
        sample = records[:args.ref_ticks]
        ref_sec = []
        for rec in sample:
            t0 = time.process_time()
            for p, lb, ub in rec.posts:
                ref.set_window(p, lb, ub)
            ref_sec.append(time.process_time() - t0)
        # the same posts on a copy of the incremental STN, to compare the results
        for rec in sample:
            base.post_windows(rec.posts)
        diff = float(np.max(np.abs(ref.earliest_times() - base.earliest_times())))
        ref_med = float(np.median(ref_sec))
        inc_med = float(np.median([r.seconds for r in sample]))
        print(f"all-pairs reference (O(n^2) per posted edge), first {len(sample)} ticks with posts: "
              f"median {_ms(ref_med)}, p99 {_ms(float(np.percentile(ref_sec, 99)))}; "
              f"incremental on the same ticks: median {_ms(inc_med)}; "
              f"ratio {ref_med / max(inc_med, 1e-9):.0f}x (all ticks: {ref_med / max(med, 1e-9):.0f}x); "
              f"earliest times agree to {diff:.1e} s")
        if args.fw_steps > 0:
            d = ref.d.copy()
            steps = min(args.fw_steps, n)
            t0 = time.process_time()
            for k in range(steps):
                floyd_warshall_step(d, k)
            fw = (time.process_time() - t0) / steps * n
            del d
            print(f"Floyd-Warshall from scratch per tick: about {_ms(fw) if fw < 1 else f'{fw:.1f} s'} "
                  f"(timed on {steps} of its {n} "
                  f"iterations); ratio to the incremental median {fw / max(med, 1e-9):.0f}x")
    return 0


def _load_model(name: str) -> RigModel:
    p = Path(name)
    if p.suffix == ".json" and p.exists():
        return load_rig_model(p)
    for d in models_search_path():
        f = d / f"{name}.json"
        if f.exists():
            return load_rig_model(f)
    raise InputError(f"--model: no rig model {name!r} (looked for {name}.json in "
                     f"{', '.join(str(d) for d in models_search_path())})")


def register(kinds: argparse._SubParsersAction) -> None:
    p = kinds.add_parser("stn", help="STN update time per 1 Hz tick against the all-pairs reference",
                         description=help_text(__doc__).split("\n\n")[0])
    p.add_argument("--plan", nargs=2, metavar=("PLAN", "INSTANCE"), help="build the network from a plan")
    p.add_argument("--points", type=int, default=5000, help="synthetic: about this many time points (5000)")
    p.add_argument("--rigs", type=int, default=5, help="synthetic: number of rigs (5)")
    p.add_argument("--model", default="pitviper-311", help="synthetic: rig model name or file (pitviper-311)")
    p.add_argument("--ticks", type=int, default=3600, help="ticks (s) of execution to simulate (3600)")
    p.add_argument("--noise", type=float, default=0.2, help="actual duration = min * (1 + noise * U(0,1)) (0.2)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--one-by-one", action="store_true", help="post each observation alone, not one batch per tick")
    p.add_argument("--ref-ticks", type=int, default=10, help="ticks replayed on the all-pairs reference (10; 0: none)")
    p.add_argument("--fw-steps", type=int, default=10, help="Floyd-Warshall iterations timed (10; 0: none)")
    p.set_defaults(func=run)
