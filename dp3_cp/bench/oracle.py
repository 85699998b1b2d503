"""``dp3 bench oracle INSTANCE``: build the transition tables of a bench, cold and from the disk cache.

Cold: a fresh :class:`~dp3_cp.motion.oracle.Oracle` with an empty cache folder
builds the table of every rig (the hole part once per rig model, then each
rig's start/park arcs) and writes it to the folder. Cached: a second fresh
oracle reads the same tables back. Prints the number of arcs, heading pairs
tried, feasible transitions, transitions per second, the cold and cached
times (wall and CPU of this process: the machine may be shared), the peak
resident memory of the process and the load average, and the transitions per candidate family.
``--workers K``: the cold tables built again on K processes, side by side (the ratio, and whether the
tables are the same).
"""
from __future__ import annotations

import argparse
import collections
import os
import resource
import tempfile
import time
from pathlib import Path

from ..instance import load_instance


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("oracle", help="time the transition tables of a bench, cold and cached")
    p.add_argument("instance", help="dp3-instance/1 file")
    p.add_argument("--cache", help="cache folder to use (default: a fresh temporary folder, removed after)")
    p.add_argument("--families", action="store_true", help="also print the transitions per candidate family")
    p.add_argument("--workers", type=int, default=1, metavar="K",
                   help="also build the cold tables on K processes, side by side with one (ratio, same tables)")
    p.set_defaults(func=run)


def _tables(oracle) -> tuple[dict, float, float]:
    t0, c0 = time.perf_counter(), time.process_time()
    tables = {r.id: oracle.table(r.id) for r in oracle.instance.rigs}
    return tables, time.perf_counter() - t0, time.process_time() - c0


def run(args: argparse.Namespace) -> int:
    from ..motion.oracle import Oracle
    instance = load_instance(args.instance)
    with tempfile.TemporaryDirectory(prefix="dp3-oracle-") as tmp:
        cache = Path(args.cache) if args.cache else Path(tmp)
        if args.cache:
            stale = [f for f in cache.glob(f"{instance.name}-*.npz")] if cache.is_dir() else []
            for f in stale:  # a cold build must not read an earlier run's files
                f.unlink()
        cold_oracle = Oracle(instance, cache_dir=cache)
        tables, cold_wall, cold_cpu = _tables(cold_oracle)
        peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        warm_oracle = Oracle(instance, cache_dir=cache)
        warm, warm_wall, warm_cpu = _tables(warm_oracle)
        files = sorted(cache.glob(f"{instance.name}-*.npz"))
        size_mib = sum(f.stat().st_size for f in files) / 2 ** 20
    par = None
    if args.workers > 1:
        par = _tables(Oracle(instance, workers=args.workers))
    models = {t.model_name for t in tables.values()}
    first = {}
    for rid, t in tables.items():
        first.setdefault(t.model_name, t)
    arcs = sum(t.stats["arcs"] for t in first.values())
    tried = sum(t.stats["pairs_tried"] for t in first.values()) + sum(t.stats["rig_pairs_tried"]
                                                                      for t in tables.values())
    feasible_holes = sum(t.stats["feasible"] for t in first.values())
    feasible_rig = sum(t.stats["rig_feasible"] for t in tables.values())
    feasible = feasible_holes + feasible_rig
    relposes = sum(p.cache_size() for p in cold_oracle._planners.values())
    same = all(warm[r].transitions.keys() == tables[r].transitions.keys() for r in tables)
    print(f"instance {instance.name}: {len(instance.targets)} holes, {len(instance.rigs)} rigs, "
          f"{len(models)} rig model(s), neighbour radius {cold_oracle.neighbour_radius():.1f} m")
    print(f"hole arcs: {arcs:.0f}; heading pairs tried: {tried:.0f} "
          f"(hole-hole {tried - sum(t.stats['rig_pairs_tried'] for t in tables.values()):.0f}, start/park "
          f"{sum(t.stats['rig_pairs_tried'] for t in tables.values()):.0f})")
    print(f"feasible transitions: {feasible:.0f} (hole-hole {feasible_holes:.0f}, start/park {feasible_rig:.0f}); "
          f"relative poses planned: {relposes}")
    print(f"cold tables: {cold_wall:.2f} s wall, {cold_cpu:.2f} s CPU; {tried / max(cold_wall, 1e-9):.0f} "
          f"pairs/s, {feasible / max(cold_wall, 1e-9):.0f} transitions/s (wall)")
    print(f"cached tables: {warm_wall:.2f} s wall, {warm_cpu:.2f} s CPU ({len(files)} files, {size_mib:.1f} MiB); "
          f"same keys as cold: {same}")
    if par is not None:
        ptab, pwall, _ = par
        same_par = all(ptab[r].transitions.keys() == tables[r].transitions.keys() for r in tables)
        worst = max((abs(ptab[r].transitions[k].duration_s - t.duration_s) for r in tables
                     for k, t in tables[r].transitions.items() if k in ptab[r].transitions), default=0.0)
        print(f"cold tables on {args.workers} processes: {pwall:.2f} s wall, {pwall / max(cold_wall, 1e-9):.2f}x "
              f"the time on one; same transitions: {same_par}, largest duration difference {worst:.2g} s")
    print(f"peak memory (resident, whole process): {peak_mib:.0f} MiB; load average {os.getloadavg()[0]:.1f}")
    if args.families:
        fam = collections.Counter(t.family for tab in tables.values() for t in tab.transitions.values())
        for name, n in fam.most_common():
            print(f"  {name}: {n}")
    return 0
