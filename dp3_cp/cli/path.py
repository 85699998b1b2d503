"""``dp3 path INSTANCE --from HOLE:HEADING --to HOLE:HEADING``: one motion of the oracle.

Prints duration, length, cusps, the manoeuvre (backing out of the hole, turns,
then a spiral-line-spiral drive forwards or in reverse) and the piles it
touches, or why no path exists; ``-o FILE.png`` draws it with its sweeps
(``--fan`` draws every transition out of ``--from`` instead). An endpoint is
``HOLE:K`` (K the index on the heading grid, or ``HOLE:DEGd`` in degrees),
``start:RIG`` or ``park:RIG``.
"""
from __future__ import annotations

import argparse

from ..errors import ExitCode, InputError
from ..instance import Instance, load_instance
from ..motion.api import Endpoint
from .common import add_force, output_path


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("path", help="plan one motion (oracle transition) and print or draw it")
    parser.add_argument("instance", help="dp3-instance/1 file")
    parser.add_argument("--from", dest="origin", required=True, help="HOLE:K, HOLE:DEGd, start:RIG")
    parser.add_argument("--to", dest="dest", help="HOLE:K, HOLE:DEGd, park:RIG (not with --fan)")
    parser.add_argument("--rig", help="rig whose model drives (default: the first rig, or the one named by "
                                      "start:/park:)")
    parser.add_argument("--piles", default="", help="comma-separated holes whose piles must be avoided")
    parser.add_argument("--fan", action="store_true",
                        help="list (and with -o draw) every transition of the table's arcs out of --from")
    parser.add_argument("-o", "--output", help="write a picture (PNG, SVG, PDF)")
    add_force(parser)
    parser.set_defaults(func=run)


def parse_endpoint(text: str, instance: Instance, what: str) -> Endpoint:
    """An endpoint from ``HOLE:K``, ``HOLE:DEGd``, ``start:RIG`` or ``park:RIG`` (InputError otherwise)."""
    name, sep, arg = text.rpartition(":")
    if not sep:
        raise InputError(f"{what}: expected HOLE:HEADING, start:RIG or park:RIG, got {text!r}")
    if name in ("start", "park"):
        rigs = [r.id for r in instance.rigs]
        if arg not in rigs:
            raise InputError(f"{what}: unknown rig {arg!r} (rigs: {', '.join(rigs)})")
        return Endpoint.start(arg) if name == "start" else Endpoint.park(arg)
    ids = {t.id for t in instance.targets}
    if name not in ids:
        raise InputError(f"{what}: unknown hole {name!r}")
    grid = instance.settings.heading_grid_deg()
    try:
        if arg.endswith("d"):
            k = instance.settings.grid_index(float(arg[:-1]))
            if k is None:
                raise ValueError
        else:
            k = int(arg)
            if not 0 <= k < len(grid):
                raise ValueError
    except ValueError:
        raise InputError(f"{what}: expected a heading index 0..{len(grid) - 1} or a grid heading in degrees "
                         f"({', '.join(f'{g:g}d' for g in grid)}), got {arg!r}") from None
    return Endpoint.hole(name, k)


def _rig(args, instance: Instance, *eps: Endpoint) -> str:
    if args.rig:
        if args.rig not in {r.id for r in instance.rigs}:
            raise InputError(f"--rig: unknown rig {args.rig!r}")
        return args.rig
    for e in eps:
        if e is not None and not e.is_hole:
            return e.ref
    return instance.rigs[0].id


def run(args: argparse.Namespace) -> int:
    from ..motion.oracle import Oracle
    instance = load_instance(args.instance)
    origin = parse_endpoint(args.origin, instance, "--from")
    dest = parse_endpoint(args.dest, instance, "--to") if args.dest else None
    if dest is None and not args.fan:
        raise InputError("--to: required unless --fan is given")
    piles = frozenset(p.strip() for p in args.piles.split(",") if p.strip())
    unknown = sorted(piles - {t.id for t in instance.targets})
    if unknown:
        raise InputError(f"--piles: unknown holes {', '.join(unknown)}")
    rig_id = _rig(args, instance, origin, dest)
    out = output_path(args.output, args.force) if args.output else None
    oracle = Oracle(instance)
    if args.fan:
        trs = oracle.fan(rig_id, origin)
        print(f"{len(trs)} transitions out of {args.origin} for {rig_id} ({instance.model_of(rig_id).name})")
        for tr in sorted(trs, key=lambda t: (t.dest, t.duration_s)):
            print(f"  -> {_fmt(tr.dest)}: {tr.duration_s:.1f} s, {tr.cusps} cusps, {manoeuvre(tr.family)}")
        if out:
            _save(out, lambda ax: _plot_fan(instance, origin, trs, rig_id, ax))
        return int(ExitCode.OK)
    tr = oracle.transition(rig_id, origin, dest, piles)
    if tr is None:
        print(f"no path from {args.origin} to {args.dest} for {rig_id}: {_why(oracle, rig_id, origin, dest, piles)}")
        return int(ExitCode.INFEASIBLE)
    print(f"{args.origin} -> {args.dest} ({rig_id}, {instance.model_of(rig_id).name})")
    print(f"duration {tr.duration_s:.1f} s, length {tr.length_m:.1f} m, cusps {tr.cusps}")
    print(f"manoeuvre: {manoeuvre(tr.family)}")
    print(f"samples {len(tr.path)}, sweep polygons {len(tr.sweeps)}")
    print(f"touches piles of: {', '.join(sorted(tr.touches)) or 'none'}")
    if piles:
        print(f"avoids piles of: {', '.join(sorted(piles))}")
    if out:
        from ..plotting.motion import plot_transition
        _save(out, lambda ax: plot_transition(instance, tr, rig_id, ax))
    return int(ExitCode.OK)


def _why(oracle, rig_id: str, origin: Endpoint, dest: Endpoint, piles: frozenset[str]) -> str:
    model = oracle.model_of(rig_id)
    for e, what in ((origin, "origin"), (dest, "destination")):
        if not oracle.endpoint_ok(e, model):
            return f"the {what} footprint is not inside the geofence (with the {oracle.params.margin} m margin) " \
                   f"or meets an obstacle"
    if origin == dest:
        return "origin and destination are the same"
    if piles and oracle.transition(rig_id, origin, dest) is not None:
        return f"every candidate found touches one of the piles {', '.join(sorted(piles))}"
    return (f"none of the manoeuvres tried (up to {oracle.params.max_tier} turns before the final curve, "
            f"{oracle.params.max_checks} candidates each) keeps clear of the geofence, obstacles and piles")


_STEPS = {"back": "back out of the hole", "turn": "one turn", "turn2": "two turns", "turn3": "three turns",
          "sls-F": "drive forwards on a spiral-line-spiral curve",
          "sls-R": "drive in reverse on a spiral-line-spiral curve"}


def manoeuvre(family: str) -> str:
    """The motion planner's family name (e.g. ``back+turn+sls-F``) in words."""
    if not family:
        return "-"
    return ", then ".join(_STEPS.get(step, step) for step in family.split("+"))


def _fmt(e: Endpoint) -> str:
    return f"{e.ref}:{e.heading}" if e.is_hole else f"{e.kind}:{e.ref}"


def _plot_fan(instance, origin, trs, rig_id, ax):
    from ..plotting.motion import plot_fan
    return plot_fan(instance, origin, trs, rig_id, ax)


def _save(path, draw) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ax = draw(None)
    ax.figure.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(ax.figure)
    print(f"wrote {path}")

