"""The executive: dispatches the plan's intervals from its STN and keeps the TTC estimate.

It knows only the plan's temporal structure (:class:`~dp3_cp.execute.plan_stn.PlanSTN`)
and what the rigs report; it could drive real rigs. At each tick (1 Hz of
plan time) it

* allows a rig to start its next interval only when every STN predecessor of
  that interval's start (points of other rigs: coordination, piles, drill-last
  rules) was reported before the tick (:meth:`Executive.may_start`);
* posts what was reported: a point that happened is fixed at its time; a
  duration shorter than the interval's minimum first lowers that minimum
  (:meth:`Executive.post_happened`); the next point of each rig still to come
  cannot happen before the end of the tick (:meth:`Executive.post_tick`);
* reads the TTC estimate: the earliest time of the last park arrival.

A rig removed from the bench (a breakdown) releases everything that waited for
it: the precedences from its points that will never happen are removed.
"""
from __future__ import annotations

from collections import defaultdict

from ..stn import ORIGIN
from .plan_stn import PlanSTN


class Executive:
    """Dispatching and monitoring over one :class:`PlanSTN` (times in s)."""

    def __init__(self, pstn: PlanSTN):
        self.pstn = pstn
        self.stn = pstn.stn
        self.happened: dict[int, float] = {ORIGIN: 0.0}  #: STN point -> time it happened (s)
        self.removed: set[str] = set()
        #: STN point -> [(constraint id, predecessor point)] over precedences from other rigs
        self.preds: dict[int, list[tuple[int, int]]] = defaultdict(list)
        owner: dict[int, str] = {}
        for rid, tl in pstn.rigs.items():
            for p in tl.points[1:]:
                owner[p] = rid
        self.owner = owner
        chain_ids = {c for tl in pstn.rigs.values() for c in tl.chain}
        ttc_ids = set(pstn.ttc_links.values())
        for cid, con in self.stn.constraints():
            if cid in chain_ids or cid in ttc_ids or con.a == ORIGIN:
                continue
            self.preds[con.b].append((cid, con.a))

    # ------------------------------------------------------------------ dispatch
    def may_start(self, rig: str, k: int, tick_t: float) -> bool:
        """May ``rig`` start its interval ``k`` during the tick starting at ``tick_t`` (s)?

        Every predecessor of the interval's start point (and, for the last interval
        before park, of the park arrival, which cannot be held) must have been
        reported before ``tick_t``.
        """
        tl = self.pstn.rigs[rig]
        pts = [tl.points[k]]
        if k + 1 < len(tl.points) and k + 1 == len(tl.points) - 1 and tl.intervals[-1].kind == "park":
            pts.append(tl.points[k + 1])
        for p in pts:
            for _, q in self.preds.get(p, ()):
                tq = self.happened.get(q)
                if tq is None or tq >= tick_t:
                    return False
        return True

    def waiting_for(self, rig: str, k: int, tick_t: float) -> list[str]:
        """Names of the points ``rig`` still waits for before its interval ``k`` (for logs)."""
        tl = self.pstn.rigs[rig]
        out = []
        for _, q in self.preds.get(tl.points[k], ()):
            tq = self.happened.get(q)
            if tq is None or tq >= tick_t:
                out.append(self.stn.name(q))
        return out

    # ------------------------------------------------------------------ posting
    def post_happened(self, rig: str, k: int, t: float) -> None:
        """Point ``k`` of ``rig``'s chain happened at ``t`` (s): fix it in the STN."""
        tl = self.pstn.rigs[rig]
        p = tl.points[k]
        if p in self.happened:
            return
        if k >= 1:
            prev = tl.points[k - 1]
            t_prev = self.happened.get(prev)
            cid = tl.chain[k - 1]
            lb = self.stn.constraint(cid).lb
            if t_prev is not None and t - t_prev < lb:
                self.stn.tighten(cid, lb=max(0.0, t - t_prev))  # shorter than the minimum: observed wins
        self.stn.happened(p, t)
        self.happened[p] = t

    def post_tick(self, pending: dict[str, int], t_next: float) -> None:
        """``pending[rig]`` (a chain index) has not happened before ``t_next`` (s): post it."""
        for rig, k in pending.items():
            p = self.pstn.rigs[rig].points[k]
            if p not in self.happened and self.stn.earliest(p) < t_next:
                self.stn.not_before(p, t_next)

    def remove_rig(self, rig: str) -> None:
        """``rig`` left the bench: drop its TTC link and every precedence from its future points."""
        if rig in self.removed:
            return
        self.removed.add(rig)
        tl = self.pstn.rigs[rig]
        future = {p for p in tl.points[1:] if p not in self.happened}
        link = self.pstn.ttc_links.pop(rig, None)
        if link is not None:
            self.stn.remove_constraint(link)
        for p, lst in self.preds.items():
            keep = []
            for cid, q in lst:
                if q in future:
                    self.stn.remove_constraint(cid)
                else:
                    keep.append((cid, q))
            lst[:] = keep

    def ttc(self) -> float:
        """The TTC estimate (s): earliest time of the last park arrival of the rigs on the bench."""
        return self.stn.earliest(self.pstn.ttc_point)
