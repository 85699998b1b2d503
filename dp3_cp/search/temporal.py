"""The temporal sub-problem of the DP3-solver (Mansouri et al. 2016, section 3.4): the STP of each rig.

A decision variable is a rig whose missions have motions and a rig but no
times; its one value is the simple temporal problem of its missions (the order
of its intervals, the sequence, minimum durations, and the ``drill_last``
rule once every rig is timed), posted to the STN (:mod:`dp3_cp.stn`), which
refuses an inconsistent one. It also lays out the rig's occupancies (sweeps,
dwells, start and park footprints) that coordination orders.
"""
from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import shapely
from shapely.geometry import Polygon

from ..motion.api import Endpoint, Transition
from ..stn import ORIGIN, InconsistentError
from .representation import Occupancy, Representation, TimeRef


class Temporal:
    """Decision variable: a rig whose missions have motions and a rig but no times; value: the STP of
    its missions (order of its intervals, the sequence, minimum durations); solver: the STN."""

    name = "temporal"

    def variables(self, st: Representation) -> list:
        if st.allocation is None:
            return []
        return [r.id for r in st.instance.rigs if r.id not in st.points]

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    @staticmethod
    def describe(st: Representation, var: str) -> str:
        """The dead end in words (for the diagnosis)."""
        last = st.instance.rules.drill_last
        return (f"the missions of {var} have no consistent times"
                + (f" (drill_last {', '.join(last)} after every other hole)" if last else ""))

    def values(self, st: Representation, var: str) -> Iterator[str]:
        yield "stp"

    def apply(self, st: Representation, var: str, value: str) -> Any | None:
        inst, stn = st.instance, st.stn
        rig = inst.rig(var)
        model = inst.models[rig.model]
        run = st.allocation.runs[var]  # type: ignore[union-attr]
        posted: list[int] = []
        pts: dict = {"visits": []}
        occ: list[Occupancy] = []
        tag = next(st.names)

        def point(name: str) -> int:
            return stn.add_point(f"{var}.{name}#{tag}")

        def exact(a: int, b: int, d: float, label: str) -> None:
            posted.append(stn.add_constraint(a, b, d, d, label))

        start_occ_start = TimeRef(ORIGIN)

        def leave(free: int | None, s: int, label: str) -> None:
            """The move starting at point ``s`` leaves where the rig stands: after ``free`` (the
            end of its last hole), which closes that dwell; or from its start pose."""
            if free is not None:
                posted.append(stn.add_constraint(free, s, 0.0, label=label))
                occ[-1] = _close(occ[-1], TimeRef(s))
            else:
                fp = _footprint_of(st, Endpoint.start(var), var)
                occ.append(Occupancy(var, "start", f"{var} start", fp, start_occ_start, TimeRef(s),
                                     _pile_touches(st, fp, model.pile_radius)))

        try:
            prev_free: int | None = None  # when the rig may leave where it stands
            for i, (h, tr) in enumerate(zip(run, st.run_tr[var])):
                s, a, ds, de, e = (point(f"{h}.{k}") for k in ("S", "A", "DS", "DE", "E"))
                exact(s, a, tr.duration_s, f"{var} move to {h}")
                exact(a, ds, model.level_s, f"{var} level {h}")
                exact(ds, de, inst.drill_time(h, model), f"{var} drill {h}")
                exact(de, e, model.delevel_s, f"{var} delevel {h}")
                leave(prev_free, s, f"{var} leaves before {h}")
                occ += _sweeps(var, f"move to {h}", tr, s, a)
                fp = _footprint_of(st, Endpoint.hole(h, st.heading[h]), var)
                occ.append(Occupancy(var, "dwell", f"{var} on {h}", fp, TimeRef(a), None,
                                     _pile_touches(st, fp, model.pile_radius, exclude=h)))
                pts["visits"].append({"hole": h, "S": s, "A": a, "DS": ds, "DE": de, "E": e, "tr": tr})
                prev_free = e
            park = st.park_tr[var]
            if park is not None:
                sp, ap = point("park.S"), point("park.A")
                exact(sp, ap, park.duration_s, f"{var} move to park")
                leave(prev_free, sp, f"{var} leaves for park")
                occ += _sweeps(var, "move to park", park, sp, ap)
                fp = _footprint_of(st, Endpoint.park(var), var)
                occ.append(Occupancy(var, "park", f"{var} park", fp, TimeRef(ap), None,
                                     _pile_touches(st, fp, model.pile_radius)))
                pts["park_S"], pts["park_arrive"] = sp, ap
            elif not run:
                fp = _footprint_of(st, Endpoint.start(var), var)
                occ.append(Occupancy(var, "start", f"{var} start (stays)", fp, start_occ_start, None,
                                     _pile_touches(st, fp, model.pile_radius)))
            # drill_last: once every rig is timed, the last holes start drilling after all others
            others_done = all(r.id in st.points for r in inst.rigs if r.id != var)
            if others_done and inst.rules.drill_last:
                all_ds = {v["hole"]: v["DS"] for p in list(st.points.values()) + [pts] for v in p["visits"]}
                last = set(inst.rules.drill_last)
                for l in last:
                    for h, p in all_ds.items():
                        if h not in last and l in all_ds:
                            posted.append(stn.add_constraint(p, all_ds[l], 0.0, label=f"{l} drilled last"))
        except InconsistentError:
            for c in reversed(posted):
                stn.remove_constraint(c)
            return None
        st.points[var] = pts
        st.occupancies[var] = occ
        st.pairs = None
        st.base_stn = None
        return (var, posted)

    def undo(self, st: Representation, token: Any) -> None:
        var, posted = token
        for c in reversed(posted):
            st.stn.remove_constraint(c)
        del st.points[var]
        del st.occupancies[var]
        st.pairs = None
        st.base_stn = None


def _close(o: Occupancy, end: TimeRef) -> Occupancy:
    return Occupancy(o.rig, o.kind, o.label, o.polygon, o.start, end, o.touches)


def _sweeps(rig: str, label: str, tr: Transition, s: int, a: int) -> list[Occupancy]:
    """The sweep polygons of a move as occupancies; the first carries the piles the move touches."""
    out = []
    for k, (poly, (t0, t1)) in enumerate(zip(tr.sweeps, np.asarray(tr.sweep_times).reshape(-1, 2))):
        out.append(Occupancy(rig, "sweep", f"{rig} {label} [{k}]", poly, TimeRef(s, float(t0)),
                             TimeRef(s, float(t1))))
    # the move as a whole (start to arrival) for the piles it touches
    out.append(Occupancy(rig, "move", f"{rig} {label}", None, TimeRef(s), TimeRef(a), frozenset(tr.touches)))
    return out


def _footprint_of(st: Representation, endpoint: Endpoint, rig: str) -> Polygon:
    return st.oracle.footprint(endpoint, rig)


def _pile_touches(st: Representation, fp: Polygon, radius: float, exclude: str | None = None) -> frozenset[str]:
    """Holes whose pile disc (``radius`` m) the footprint touches."""
    ids = [t.id for t in st.instance.targets]
    pts = shapely.points(np.array([st.pos[h] for h in ids]))
    d = shapely.distance(fp, pts)
    return frozenset(h for h, dd in zip(ids, d) if dd < radius - 1e-3 and h != exclude)
