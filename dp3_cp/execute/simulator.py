"""The simulated bench: rigs that follow their planned paths at 1 Hz of plan time.

The simulator plays the machines for the :class:`~dp3_cp.execute.executive.Executive`:
each tick ``[t, t + 1)`` every rig advances through its intervals; a rig starts
its next interval only when the executive allows it (all STN predecessors
reported before the tick) and otherwise holds where it is, which is the first
pose of the interval it may not start yet (the end of the one it is in, inside
that interval's polygon). Actual durations come from the seeded
:class:`~dp3_cp.execute.durations.DurationModel` plus the injected
contingencies (:mod:`~dp3_cp.execute.contingency`). A move piece is driven on its
planned samples with the planned driving times stretched by the move's
slowdown factor (>= 1), so no speed limit of the plan is broken.

State changes are *events* (``start``, ``arrive``, ``stop``, ``breakdown``,
``replan``), applied by :meth:`Simulator.apply`; a tick first decides its events
from the state, then applies them and posts them to the executive. The event
log (:mod:`~dp3_cp.execute.records`) stores them per tick, so a killed run is
resumed by applying the logged events again: the state, the STN and the
random draws (seeded by name, not by order) come out exactly as they were.

What happened is recorded as an executed plan (``dp3-plan/1`` with
``"executed": true``): the samples actually driven with their times, a wait as
a repeated pose (inside a move) or as a gap between legs, a drill held until a
motion near its pile is over as a longer drill leg, and for a broken-down rig
``removed_at_s`` with its legs cut at that time.

The re-plans after a breakdown or a rig falling behind are :mod:`.responses`' (a mixin); a rig's
mode and state are :mod:`.rig_state`'s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from ..instance import Instance
from ..plan import PARK, Activity, Move, Plan, RigPlan, T, parse_plan
from .contingency import Breakdown, Contingency, Delay, Stop
from .durations import DurationModel
from .executive import Executive
from .plan_stn import PlanSTN, build_plan_stn
from .replan import ParkPath, Planner
from .responses import Responses
from .rig_state import HOLD, PARKED, REMOVED, RUN, RigState


@dataclass
class TickRecord:
    """One tick: its start time (s), the events applied, the TTC estimate after them (s)."""

    t: float
    events: list[dict]
    ttc: float


class Simulator(Responses):
    """A simulated run of ``plan`` on ``instance`` under ``durations`` and ``contingencies``."""

    def __init__(self, instance: Instance, plan: Plan, durations: DurationModel,
                 contingencies: Iterable[Contingency] = ()):
        self.instance = instance
        self.plan = plan
        self.durations = durations
        self.contingencies = list(contingencies)
        self.pstn: PlanSTN = build_plan_stn(instance, plan)
        self.executive = Executive(self.pstn)
        self.planned_ttc = self.executive.ttc()
        self.state: dict[str, RigState] = {}
        for rp in plan.rigs:
            tl = self.pstn.rigs[rp.id]
            if len(tl.points) == 1:
                self.state[rp.id] = RigState(PARKED, 0)
            else:
                self.state[rp.id] = RigState(HOLD, 1)
        self.t = 0.0  #: start of the next tick (s)
        self.history: list[tuple[float, float]] = []  #: (tick time, TTC estimate) (s)
        self.contingency_log: list[tuple[float, str]] = []  #: (time, description) for plots
        self._stops = sorted((c for c in self.contingencies if isinstance(c, Stop)), key=lambda c: (c.t, c.rig))
        self._breaks = {c.rig: c for c in self.contingencies if isinstance(c, Breakdown)}
        self._delays = {(c.rig, c.hole, c.kind): c.seconds for c in self.contingencies if isinstance(c, Delay)}
        self._stops_done: set[int] = set()
        #: plans the orphaned holes after a breakdown (see :mod:`.replan`); None: no re-planning
        self.planner: Planner | None = None
        #: re-plan a breakdown's orphans jointly with the other rigs' remaining work (else: append them)
        self.joint = True
        self.notes: list[str] = []  #: what re-planning did (for people)
        #: re-balance when the TTC estimate exceeds the reference by this fraction (None: never)
        self.replan_threshold: float | None = None
        self.park_path: ParkPath | None = None  #: motions to park for a re-balanced rig
        self.ttc_ref = self.planned_ttc  #: the TTC (s) the threshold is measured against

    # ------------------------------------------------------------------ queries
    @property
    def done(self) -> bool:
        return all(s.mode in (PARKED, REMOVED) for s in self.state.values())

    def intervals(self, rig: str):
        return self.pstn.rigs[rig].intervals

    # ------------------------------------------------------------------ durations
    def _move_factor(self, rig: str, leg: int) -> float:
        mv = self.plan.rig(rig).legs[leg]
        assert isinstance(mv, Move)
        f = self.durations.tram_factor(rig, mv.origin, mv.dest)
        extra = self._delays.get((rig, mv.dest, "move"), 0.0)
        nom = self.pstn.rigs[rig].nominal[leg]
        total = float(nom[-1, T] - nom[0, T])
        if extra > 0 and total > 0:
            f += extra / total
        return f

    def _activity_s(self, rig: str, kind: str, target: str, min_s: float) -> float:
        d = self.durations.activity_s(rig, target, kind, min_s)
        return d + self._delays.get((rig, target, kind), 0.0)

    # ------------------------------------------------------------------ events
    def apply(self, ev: dict) -> None:
        """Apply one event to the state and post it to the executive."""
        kind = ev["e"]
        rig = ev.get("rig")
        st = self.state[rig] if rig is not None else None
        if kind == "start":
            k, t = ev["k"], ev["t"]
            iv = self.intervals(rig)[k]
            self.executive.post_happened(rig, k, t)
            self._record_start(rig, st, iv, t, ev)
            st.mode, st.k, st.start_t = RUN, k, t
            key = (rig, iv.target, iv.kind)
            first_piece = iv.kind != "move" or iv.rows[0] == 0
            if key in self._delays and first_piece:
                self.contingency_log.append((t, f"delay {rig} {iv.target} {iv.kind} {self._delays[key]:g} s"))
            if iv.kind == "move":
                nom = self.pstn.rigs[rig].nominal[iv.leg]
                a, b = iv.rows
                st.sched = t + (nom[a:b + 1, T] - nom[a, T]) * ev["f"]
                st.holds = {}
                st.end_t = float(st.sched[-1])
            else:
                st.sched = None
                st.end_t = t + ev["d"]
        elif kind == "arrive":
            k, t = ev["k"], ev["t"]
            iv = self.intervals(rig)[k]
            self._record_arrive(rig, st, iv, t)
            st.mode, st.k, st.arrived_t, st.sched = HOLD, k + 1, t, None
            if self.intervals(rig)[k + 1].kind == "park":
                st.mode = PARKED
                self.executive.post_happened(rig, k + 1, t)
        elif kind == "stop":
            t, s = ev["t"], ev["s"]
            self._stops_done.add(ev["i"])
            self.contingency_log.append((t, f"stop {rig} {s:g} s"))
            if st.mode == RUN and st.sched is not None:
                # halt on arriving at the next sample (or where it stands), then drive on
                i = min(int(np.searchsorted(st.sched, t - 1e-9)), len(st.sched) - 1)
                st.holds[i] = st.holds.get(i, 0.0) + s
                st.sched = st.sched.copy()
                st.sched[i + 1:] += s
                st.end_t += s
            elif st.mode == RUN:
                st.end_t += s
            elif st.mode == HOLD:
                st.blocked_until = max(st.blocked_until, t + s)
        elif kind == "replan":
            self.contingency_log.append((ev["t"], "re-plan"))
            self._rebuild(parse_plan(ev["plan"], "event log (replan)"))
        elif kind == "note":
            self.notes.append(ev["text"])
        elif kind == "reference":
            self.ttc_ref = ev["ttc"]
        elif kind == "breakdown":
            t = ev["t"]
            self.contingency_log.append((t, f"breakdown {rig}"))
            self._record_breakdown(rig, st, t)
            st.mode, st.removed_at = REMOVED, t
            self.executive.remove_rig(rig)
        else:  # pragma: no cover - the log is written by this module
            raise ValueError(f"unknown event {kind!r}")

    # ------------------------------------------------------------------ one tick
    def _next_contingency(self, rig: str, until: float) -> tuple[float, dict] | None:
        best = None
        for i, c in enumerate(self._stops):
            if i in self._stops_done or c.rig != rig or c.t >= until:
                continue
            best = (max(c.t, self.t), {"e": "stop", "rig": rig, "t": max(c.t, self.t), "s": c.seconds, "i": i})
            break
        b = self._breaks.get(rig)
        if b is not None and b.t < until and self.state[rig].mode not in (REMOVED,):
            tb = max(b.t, self.t)
            if best is None or tb < best[0]:
                best = (tb, {"e": "breakdown", "rig": rig, "t": tb})
        return best

    def _advance(self, rig: str, t0: float, t1: float) -> list[dict]:
        """Events of ``rig`` within the tick ``[t0, t1)``, applied as they are decided."""
        out: list[dict] = []
        st = self.state[rig]
        for _ in range(100000):
            if st.mode == REMOVED:
                break
            cont = self._next_contingency(rig, t1)
            if st.mode == PARKED:
                if cont is not None:  # a parked rig ignores stops; a breakdown still takes it off
                    ev = cont[1]
                    if ev["e"] == "stop":
                        self._stops_done.add(ev["i"])
                        continue
                    out.append(ev)
                    self.apply(ev)
                break
            if st.mode == RUN:
                if cont is not None and cont[0] <= st.end_t:
                    out.append(cont[1])
                    self.apply(cont[1])
                    continue
                if st.end_t < t1:
                    ev = {"e": "arrive", "rig": rig, "k": st.k, "t": st.end_t}
                    out.append(ev)
                    self.apply(ev)
                    continue
                break
            # HOLD
            start = max(st.arrived_t, t0, st.blocked_until)
            if cont is not None and cont[0] <= start:
                out.append(cont[1])
                self.apply(cont[1])
                continue
            if start >= t1 or not self.executive.may_start(rig, st.k, t0):
                break
            ev = self._start_event(rig, st.k, start)
            out.append(ev)
            self.apply(ev)
        return out

    def _start_event(self, rig: str, k: int, t: float) -> dict:
        iv = self.intervals(rig)[k]
        ev: dict[str, Any] = {"e": "start", "rig": rig, "k": k, "t": t}
        if iv.kind == "move":
            ev["f"] = self._move_factor(rig, iv.leg)
        else:
            ev["d"] = self._activity_s(rig, iv.kind, iv.target, iv.min_s)
        return ev

    def pending(self) -> dict[str, int]:
        """Per rig on the bench, the chain index of its next point still to happen."""
        out = {}
        for rid, st in self.state.items():
            if st.mode == RUN:
                out[rid] = st.k + 1
            elif st.mode == HOLD:
                out[rid] = st.k
        return out

    def tick(self) -> TickRecord:
        """Advance every rig through ``[t, t + 1)``, post to the executive, record the TTC."""
        t0, t1 = self.t, self.t + 1.0
        events: list[dict] = []
        for rid in sorted(self.state):
            events += self._advance(rid, t0, t1)
        return self.close_tick(events)

    def close_tick(self, events: list[dict], generate: bool = True) -> TickRecord:
        """Finish the tick whose events were applied: re-plan after a breakdown, post, estimate,
        re-balance when the estimate passed the threshold."""
        t1 = self.t + 1.0
        if generate and any(ev["e"] == "breakdown" for ev in events):
            for ev in self._replan_events():
                events.append(ev)
                self.apply(ev)
        self.executive.post_tick(self.pending(), t1)
        ttc = self.executive.ttc()
        if (generate and self.replan_threshold is not None and self.planner is not None
                and ttc > self.ttc_ref * (1.0 + self.replan_threshold)):
            for ev in self._rebalance_events(ttc) + [{"e": "reference", "ttc": ttc}]:
                events.append(ev)
                self.apply(ev)
            self.executive.post_tick(self.pending(), t1)
            ttc = self.executive.ttc()
        rec = TickRecord(self.t, events, ttc)
        self.history.append((self.t, rec.ttc))
        self.t = t1
        return rec

    def replay(self, rec: dict) -> None:
        """Re-apply a logged tick (``{"t", "events", "ttc"}``) on resume."""
        if abs(rec["t"] - self.t) > 1e-9:
            raise ValueError(f"event log: tick at {rec['t']} s, expected {self.t} s")
        for ev in rec["events"]:
            self.apply(ev)
        self.close_tick(list(rec["events"]), generate=False)

    # ------------------------------------------------------------------ executed record
    def _record_start(self, rig: str, st: RigState, iv, t: float, ev: dict) -> None:
        legs = st.legs
        if iv.kind == "move":
            nom = self.pstn.rigs[rig].nominal[iv.leg]
            a, _ = iv.rows
            if not legs or legs[-1][1] != iv.leg:
                # a new move leg; a drill held for a pile ends when the rig leaves it
                mv = self.plan.rig(rig).legs[iv.leg]
                legs.append(["move", iv.leg, {"from": mv.origin, "to": mv.dest, "rows": []}])
            rows = legs[-1][2]["rows"]
            if rows and t > rows[-1][0] + 1e-9:
                hold = rows[-1].copy()
                hold[0] = t
                rows.append(hold)
            elif not rows:
                first = nom[a].copy()
                first[0] = t
                rows.append(first)
        else:
            if legs and legs[-1][0] == "drill" and iv.kind == "delevel":
                legs[-1][2]["t_end"] = t  # the pile appears only when the rig moves on
            legs.append([iv.kind, iv.leg, {"target": iv.target, "t_start": t, "t_end": None}])

    def _piece_rows(self, rig: str, st: RigState, until: float = math.inf) -> list[np.ndarray]:
        """The samples of the running move piece driven up to ``until`` (s), stops as repeated poses.

        The piece's first sample is already recorded (it is where the rig departed).
        """
        iv = self.intervals(rig)[st.k]
        nom = self.pstn.rigs[rig].nominal[iv.leg]
        a, b = iv.rows
        out = []
        for i in range(0, b - a + 1):
            if i > 0:
                if st.sched[i] > until + 1e-9:
                    break
                r = nom[a + i].copy()
                r[0] = st.sched[i]
                out.append(r)
            hold = st.holds.get(i, 0.0)
            if hold > 0:
                r = nom[a + i].copy()
                r[0] = min(st.sched[i] + hold, until)
                if r[0] > st.sched[i] + 1e-9:
                    out.append(r)
        return out

    def _record_arrive(self, rig: str, st: RigState, iv, t: float) -> None:
        leg = st.legs[-1]
        if iv.kind == "move":
            leg[2]["rows"].extend(self._piece_rows(rig, st))
        else:
            leg[2]["t_end"] = t

    def _record_breakdown(self, rig: str, st: RigState, t: float) -> None:
        legs = st.legs
        if st.mode == RUN and legs:
            iv = self.intervals(rig)[st.k]
            leg = legs[-1]
            if iv.kind == "move":
                rows = leg[2]["rows"]
                rows.extend(self._piece_rows(rig, st, until=t))
                if rows[-1][0] < t - 1e-9:
                    hold = rows[-1].copy()
                    hold[0] = t
                    rows.append(hold)
            else:
                leg[2]["t_end"] = t
        elif st.mode == HOLD and legs and legs[-1][0] == "move" and legs[-1][2]["to"] != PARK:
            iv_next = self.intervals(rig)[st.k]
            if iv_next.kind == "move" and iv_next.leg == legs[-1][1]:  # held inside a move
                rows = legs[-1][2]["rows"]
                hold = rows[-1].copy()
                hold[0] = t
                rows.append(hold)
        elif st.mode == HOLD and legs and legs[-1][0] == "drill" and legs[-1][2]["t_end"] is not None:
            legs[-1][2]["t_end"] = t  # a drill held for a pile and never finished: cut short

    def executed_plan(self) -> Plan:
        """What happened so far as ``dp3-plan/1`` with ``executed: true``."""
        rigs = []
        for rp in self.plan.rigs:
            st = self.state[rp.id]
            legs = []
            for kind, _, data in st.legs:
                if kind == "move":
                    if len(data["rows"]) == 0:
                        continue
                    legs.append(Move(data["from"], data["to"], np.array(data["rows"], float)))
                else:
                    end = data["t_end"]
                    if end is None:
                        continue
                    legs.append(Activity(kind, data["target"], data["t_start"], end))
            rigs.append(RigPlan(rp.id, tuple(legs), st.removed_at))
        arrivals = [r.t_end for r in rigs if r.removed_at_s is None]
        solver = {"name": "dp3-simulate", "planned_ttc_s": self.planned_ttc, "seed": self.durations.seed,
                  "noise": self.durations.noise, "contingencies": [str(c) for c in self.contingencies]}
        return Plan(self.plan.instance, max(arrivals, default=0.0), tuple(rigs), solver, executed=True)

    # ------------------------------------------------------------------ switching plans (re-plans: .responses)
    def _executive_for(self, plan: Plan) -> tuple[PlanSTN, Executive]:
        """The STN and executive of ``plan`` with everything that happened so far posted."""
        skip = {rid for rid, st in self.state.items() if st.mode == REMOVED}
        pstn = build_plan_stn(self.instance, plan, skip=skip)
        exe = Executive(pstn)
        for rid, tl in self.pstn.rigs.items():
            if rid not in pstn.rigs:
                continue
            for j, p in enumerate(tl.points[1:], start=1):
                t = self.executive.happened.get(p)
                if t is not None:
                    exe.post_happened(rid, j, t)
        return pstn, exe

    def _rebuild(self, plan: Plan) -> None:
        """Switch to ``plan`` (same legs so far for every rig on the bench), keeping what happened."""
        order = {rp.id: k for k, rp in enumerate(self.plan.rigs)}
        plan = Plan(plan.instance, plan.ttc_s, tuple(sorted(plan.rigs, key=lambda r: order[r.id])),
                    plan.solver, plan.executed)
        self.pstn, self.executive = self._executive_for(plan)
        self.plan = plan
