"""The motion-planning sub-problem of the DP3-solver (Mansouri et al. 2016, section 3.2): approach headings.

A decision variable is the last hole of the order while it has no heading; its
values are the allowed grid headings (``rules.headings``), ranked by h_mp^val;
solve-mp asks the motion oracle for a motion from the predecessor's pose that
keeps clear of the piles of every preceding hole.
"""
from __future__ import annotations

import math
from typing import Any, Iterator

from ..motion.api import Endpoint
from .heuristics import rank_headings
from .representation import Representation


class Motion:
    """Decision variable: the last hole of the order while it has no heading; values: grid headings,
    validated by the oracle from the predecessor's pose around the piles of all preceding holes
    (the first hole from the start pose of the rig nearest to it)."""

    name = "motion"

    def variables(self, st: Representation) -> list:
        if st.order and st.order[-1] not in st.heading:
            return [st.order[-1]]
        return []

    def choose(self, st: Representation, variables: list) -> Any:
        return variables[0]

    def values(self, st: Representation, var: str) -> Iterator[int]:
        inst = st.instance
        grid = inst.settings.heading_grid_deg()
        allowed = [k for k, h in enumerate(grid) if h in inst.allowed_headings_deg(var)]
        if len(st.order) > 1:
            prev = st.order[-2]
            origin_heading: int | None = st.heading[prev]
            ox, oy = st.pos[prev]
        else:
            rig_id, _ = self.origin(st, var)
            start = st.instance.rig(rig_id).start
            step = 360.0 / len(grid)
            origin_heading = int(round((start.heading_deg - inst.settings.heading_offset_deg) / step)) % len(grid)
            ox, oy = start.x, start.y
        hx, hy = st.pos[var]
        travel = math.atan2(hy - oy, hx - ox)
        yield from rank_headings(var, allowed, st.rows, st.order, st.heading, origin_heading, len(grid), travel,
                                 math.radians(inst.settings.heading_offset_deg))

    def origin(self, st: Representation, hole: str) -> tuple[str, Endpoint]:
        i = st.order.index(hole)
        if i == 0:
            t = st.pos[hole]
            rig = min(st.instance.rigs, key=lambda r: math.dist((r.start.x, r.start.y), t))
            if rig.model != st.instance.rig(st.reference_rig).model:
                rig = st.instance.rig(st.reference_rig)
            return rig.id, Endpoint.start(rig.id)
        prev = st.order[i - 1]
        return st.reference_rig, Endpoint.hole(prev, st.heading[prev])

    def apply(self, st: Representation, var: str, value: int) -> Any | None:
        rig, origin = self.origin(st, var)
        piles = frozenset(st.order[:-1])
        tr = st.oracle.transition(rig, origin, Endpoint.hole(var, value), piles)
        if tr is None:
            return None
        st.heading[var] = value
        st.link[var] = tr
        return var

    def undo(self, st: Representation, token: Any) -> None:
        del st.heading[token]
        del st.link[token]
