"""What the simulator does when the plan no longer holds (a mixin of
:class:`~dp3_cp.execute.simulator.Simulator`): the holes a broken-down rig leaves are re-planned for
the rigs still on the bench, after their own work or jointly with it from where each rig is
(:mod:`.replan`), and a rig that falls behind gives its last unstarted holes to the others when
that shortens the estimated TTC. Each response is a list of events (a ``note``, and a ``replan``
carrying the new plan) for the simulator to apply.

Units: seconds.
"""
from __future__ import annotations

import math

from ..plan import Move, Plan, RigPlan
from ..verify import verify
from .replan import Takeover, WarmStart, joint_instance, splice, splice_joint, sub_instance, truncate
from .rig_state import HOLD, PARKED, REMOVED, RUN


class Responses:
    """The re-plans of a :class:`~dp3_cp.execute.simulator.Simulator` (its ``plan``, ``state``,
    ``planner``, ``executive``, ``pstn`` and ``t``)."""

    def drilled(self) -> set[str]:
        """Holes whose drilling is over (their de-levelling has started), by any rig."""
        return {data["target"] for st in self.state.values() for kind, _, data in st.legs if kind == "delevel"}

    def orphans(self) -> list[str]:
        """Holes of removed rigs that are not drilled, in their planned order."""
        done = self.drilled()
        out = []
        for rp in self.plan.rigs:
            if self.state[rp.id].mode == REMOVED:
                out += [h for h in rp.drilled() if h not in done and h not in out]
        return out

    def eligible(self) -> list[str]:
        """Rigs on the bench that have not started their move to park (they can take more holes)."""
        out = []
        for rp in self.plan.rigs:
            st = self.state[rp.id]
            if st.mode not in (RUN, HOLD) or not rp.legs:
                continue
            last_leg = len(rp.legs) - 1
            first = next(iv.index for iv in self.intervals(rp.id) if iv.leg == last_leg)
            if st.k < first:
                out.append(rp.id)
        return out

    def _replan_events(self) -> list[dict]:
        orphans = self.orphans()
        if not orphans:
            return []
        if self.planner is None:
            return [{"e": "note", "text": f"t={self.t:.0f} s: no re-planning; holes left undrilled: "
                                          f"{', '.join(orphans)}"}]
        rigs = self.eligible()
        if not rigs:
            return [{"e": "note", "text": f"t={self.t:.0f} s: no rig can take the holes "
                                          f"{', '.join(orphans)} (all are parking)"}]
        notes: list[dict] = []
        if self.joint:
            joint = self._joint_replan_events(orphans, rigs)
            if joint and joint[-1]["e"] == "replan":
                return joint
            notes = joint
        sub = self.planner(sub_instance(self.instance, orphans, rigs), WarmStart.from_plan(self.plan, orphans))
        if sub is None:
            return notes + [{"e": "note", "text": f"t={self.t:.0f} s: the planner found no plan for "
                                                  f"{', '.join(orphans)} with {', '.join(rigs)}"}]
        after = max(self.plan.ttc_s, max(leg.t_end for rp in self.plan.rigs for leg in rp.legs), self.t + 1.0)
        new = self._with_removed(splice(self.instance, self._on_bench(), sub, after))
        return notes + [{"e": "note", "text": f"t={self.t:.0f} s: re-planned {', '.join(orphans)} for "
                                              f"{', '.join(rigs)} after their own work "
                                              f"({sub.solver.get('name', 'planner')} plan, TTC {sub.ttc_s:.0f} s "
                                              f"of its own)"},
                        {"e": "replan", "t": self.t, "plan": new.to_json()}]

    def _on_bench(self) -> Plan:
        """The current plan without the rigs that have left the bench (what a re-plan splices into)."""
        return Plan(self.plan.instance, self.plan.ttc_s,
                    tuple(rp for rp in self.plan.rigs if self.state[rp.id].mode != REMOVED), self.plan.solver, False)

    def _with_removed(self, plan: Plan) -> Plan:
        """``plan`` (a re-plan of the rigs on the bench) with every removed rig back in, legless, as not executed."""
        removed = tuple(RigPlan(rp.id, (), self.state[rp.id].removed_at) for rp in self.plan.rigs
                        if self.state[rp.id].mode == REMOVED)
        return Plan(plan.instance, plan.ttc_s, plan.rigs + removed, plan.solver, False)

    def takeovers(self, rigs: list[str]) -> list[Takeover]:
        """Where each of ``rigs`` takes over in a joint re-plan (see :class:`~.replan.Takeover`)."""
        out = []
        for rid in rigs:
            rp = self.plan.rig(rid)
            started = [i for i, leg in enumerate(rp.legs) if isinstance(leg, Move) and self._move_started(rid, i)]
            tk = Takeover.of(self.instance, self.plan, rid, started[-1] if started else -1)
            if tk is not None:
                out.append(tk)
        return out

    def _joint_replan_events(self, orphans: list[str], rigs: list[str]) -> list[dict]:
        """Re-plan ``orphans`` with every one of ``rigs``' holes after its current one, from where each
        will be (:mod:`.replan`, joint re-plan); a note alone when no verified plan is found."""
        tks = self.takeovers(rigs)
        if not tks:
            return []
        sub_inst = joint_instance(self.instance, orphans, tks)
        warm = WarmStart.from_plan(self.plan, orphans, {tk.rig: tk.pending for tk in tks})
        sub = self.planner(sub_inst, warm)
        problems = ["no plan"] if sub is None else verify(sub_inst, sub)
        if problems:
            return [{"e": "note", "text": f"t={self.t:.0f} s: joint re-plan of {len(sub_inst.targets)} holes for "
                                          f"{', '.join(tk.rig for tk in tks)}: no verified plan "
                                          f"({problems[0]}); appending the orphans instead"}]
        after = max([tk.free_s for tk in tks] + [self.t + 1.0])
        new = self._with_removed(splice_joint(self._on_bench(), sub, tks, after))
        shares = ", ".join(f"{tk.rig}: {len(sub.rig(tk.rig).drilled())} holes "
                           f"({sum(h in orphans for h in sub.rig(tk.rig).drilled())} orphaned)" for tk in tks)
        return [{"e": "note", "text": f"t={self.t:.0f} s: joint re-plan of {', '.join(orphans)} with the remaining "
                                      f"work of {', '.join(tk.rig for tk in tks)} from their current holes "
                                      f"({sub.solver.get('name', 'planner')} plan, TTC {sub.ttc_s:.0f} s of its own; "
                                      f"{shares})"},
                {"e": "replan", "t": self.t, "plan": new.to_json()}]

    def _critical(self) -> str | None:
        best, rig = -math.inf, None
        for rid, st in self.state.items():
            if st.mode in (RUN, HOLD):
                e = self.executive.stn.earliest(self.pstn.rigs[rid].final_point)
                if e > best:
                    best, rig = e, rid
        return rig

    def _move_started(self, rig: str, leg: int) -> bool:
        st = self.state[rig]
        first = next(iv.index for iv in self.intervals(rig) if iv.leg == leg)
        return st.k > first or (st.k == first and st.mode == RUN)

    def _rebalance_events(self, ttc: float) -> list[dict]:
        """Give the last of the critical rig's unstarted holes to every rig that can take work; keep it if
        it helps. As many holes go as cover half the critical rig's lead over the rig that finishes
        first (the critical rig's mean time per hole in the plan), at least one: all of them would
        overload the others."""
        rig = self._critical()
        if rig is None or self.park_path is None:
            return []
        rp = self.plan.rig(rig)
        moves = {leg.dest: i for i, leg in enumerate(rp.legs) if isinstance(leg, Move)}
        holes = rp.drilled()
        started = [h for h in holes if self._move_started(rig, moves[h])]
        rest = [h for h in holes if h not in started]
        if not started or not rest:
            return [{"e": "note", "text": f"t={self.t:.0f} s: TTC {ttc:.0f} s past the threshold; "
                                          f"nothing of {rig} to re-balance"}]
        others = [self.executive.stn.earliest(self.pstn.rigs[rid].final_point) for rid, st in self.state.items()
                  if rid != rig and st.mode in (RUN, HOLD, PARKED)]
        per_hole = (rp.t_end - rp.legs[0].t_start) / max(1, len(holes))
        lead = ttc - min(others) if others else math.inf
        n_give = len(rest) if not math.isfinite(lead) or per_hole <= 0 else \
            min(len(rest), max(1, math.ceil(lead / (2.0 * per_hole))))
        started, rest = started + rest[:len(rest) - n_give], rest[len(rest) - n_give:]
        last = started[-1]
        arrive = rp.legs[moves[last]]
        heading = float(arrive.path[-1, 3])
        keep = frozenset(t.id for t in self.instance.targets if t.id not in set(rest))
        path = self.park_path(rig, last, heading, keep)
        if path is None:
            return [{"e": "note", "text": f"t={self.t:.0f} s: no motion from {last} to park for {rig}"}]
        cut = truncate(self.instance, self._on_bench(), rig, last, path)
        takers = [r.id for r in cut.rigs if self.state[r.id].mode in (RUN, HOLD)
                  and (r.id == rig or not self._move_started(r.id, len(r.legs) - 1))]
        sub = self.planner(sub_instance(self.instance, rest, takers), WarmStart.from_plan(self.plan, rest))
        if sub is None:
            return [{"e": "note", "text": f"t={self.t:.0f} s: the planner found no plan for {', '.join(rest)}"}]
        after = max(max(leg.t_end for r in cut.rigs for leg in r.legs), self.t + 1.0)
        new = self._with_removed(splice(self.instance, cut, sub, after))
        _, trial = self._executive_for(new)
        trial.post_tick(self.pending(), self.t + 1.0)
        estimate = trial.ttc()
        if estimate >= ttc - 1e-6:
            return [{"e": "note", "text": f"t={self.t:.0f} s: re-balancing {', '.join(rest)} of {rig} would give "
                                          f"TTC {estimate:.0f} s, not better than {ttc:.0f} s: kept the plan"}]
        return [{"e": "note", "text": f"t={self.t:.0f} s: re-balanced {', '.join(rest)} of {rig} over "
                                      f"{', '.join(takers)}: TTC {ttc:.0f} -> {estimate:.0f} s"},
                {"e": "replan", "t": self.t, "plan": new.to_json()}]
