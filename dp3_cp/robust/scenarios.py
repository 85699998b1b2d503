"""Per-run contingencies drawn from stated distributions: what one simulated shift of a plan meets.

:class:`Uncertainty` holds the distributions (the options of ``dp3 robust``);
:func:`draw` turns it and a run's seed into the duration model and the list of
contingencies the simulator (:func:`dp3_cp.execute.run.simulate`) runs with.

* drilling (``drill_cv``): each hole's drilling time is its nominal time times
  a lognormal factor with mean 1 and coefficient of variation ``drill_cv``
  (``sigma^2 = ln(1 + cv^2)``, ``mu = -sigma^2 / 2``); drawn per hole, so every
  plan of a bench meets the same rock at the same hole for the same seed;
* tramming (``tram_cv``): each move's driving times are stretched by
  ``max(1, L)``, ``L`` lognormal with mean 1 and CV ``tram_cv``, drawn per
  (rig, from, to): the planned speeds are the rig's limits, so the faster half
  of the distribution is clipped to nominal;
* levelling and de-levelling stay nominal;
* unplanned stops (``stop_rate``, per rig-hour): a Poisson process per rig
  over ``[0, horizon_factor x nominal TTC]``, each stop lasting a lognormal
  time with mean ``stop_mean_s`` (s) and CV ``stop_cv`` (a stop of a parked rig
  is ignored by the simulator);
* breakdowns (``breakdown_rate``, per rig-hour): each rig's time to failure is
  exponential with that rate; it breaks down when that falls inside its own
  planned working time (start to the end of its last de-levelling), and its
  holes are re-planned for the others.

Every draw comes from a generator seeded by the run's seed and the name of
what is drawn (as in :mod:`dp3_cp.execute.durations`), so a run's scenario
depends only on (seed, uncertainty, bench, plan's rig work times), never on
the order or the machine it runs on: serial runs and runs on a Dask cluster
meet the same scenarios.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from ..errors import InputError, Problem
from ..execute.contingency import Breakdown, Contingency, Stop
from ..execute.durations import DurationModel, _rng
from ..instance import Instance
from ..plan import Activity, Plan


@dataclass(frozen=True)
class Uncertainty:
    """The distributions of one scenario (rates per rig-hour, durations in s, CVs dimensionless)."""

    drill_cv: float = 0.0
    tram_cv: float = 0.0
    stop_rate: float = 0.0
    stop_mean_s: float = 900.0
    stop_cv: float = 1.0
    breakdown_rate: float = 0.0
    horizon_factor: float = 2.0  #: stops are drawn over this many times the plan's nominal TTC

    def check(self) -> "Uncertainty":
        """Self, after checking every value (raises InputError naming the option)."""
        for f in fields(self):
            v = getattr(self, f.name)
            positive = f.name in ("stop_mean_s", "horizon_factor")
            if not (isinstance(v, (int, float)) and math.isfinite(v) and (v > 0 if positive else v >= 0)):
                opt = "--" + f.name.removesuffix("_s").replace("_", "-")
                raise InputError(Problem(opt, "", f"expected a {'positive' if positive else 'non-negative'} "
                                                  f"number, got {v!r}"))
        return self

    def to_json(self) -> dict:
        return asdict(self)


def lognormal_params(mean: float, cv: float) -> tuple[float, float]:
    """(mu, sigma) of the lognormal distribution with this mean and coefficient of variation."""
    s2 = math.log1p(cv * cv)
    return math.log(mean) - s2 / 2.0, math.sqrt(s2)


def _lognormal(mean: float, cv: float, seed: int, *names: str) -> float:
    if cv <= 0:
        return float(mean)
    mu, sigma = lognormal_params(mean, cv)
    return float(math.exp(mu + sigma * _rng(seed, *names).standard_normal()))


@dataclass(frozen=True)
class ScenarioDurations(DurationModel):
    """Actual durations of one scenario: lognormal drilling and (clipped) tramming factors, see the module."""

    drill_cv: float = 0.0
    tram_cv: float = 0.0

    def activity_s(self, rig: str, hole: str, kind: str, nominal_s: float) -> float:
        """Drilling: nominal x the hole's lognormal factor; levelling and de-levelling: nominal (s)."""
        if kind != "drill":
            return float(nominal_s)
        return float(nominal_s) * _lognormal(1.0, self.drill_cv, self.seed, "drill-cv", hole)

    def tram_factor(self, rig: str, origin: str, dest: str) -> float:
        """``max(1, L)`` for the move ``origin -> dest`` of ``rig``."""
        return max(1.0, _lognormal(1.0, self.tram_cv, self.seed, "tram-cv", rig, origin, dest))


@dataclass(frozen=True)
class Scenario:
    """What one run meets: its duration model and its contingencies (stops, breakdowns)."""

    durations: ScenarioDurations
    contingencies: tuple[Contingency, ...]


def _work_span(plan: Plan, rig: str) -> tuple[float, float]:
    """(first leg start, last activity end) of ``rig`` in ``plan`` (s); (0, 0) for a rig without work."""
    rp = plan.rig(rig)
    acts = [leg for leg in rp.legs if isinstance(leg, Activity)]
    if not acts:
        return 0.0, 0.0
    return float(rp.legs[0].t_start), float(acts[-1].t_end)


def draw(instance: Instance, plan: Plan, seed: int, unc: Uncertainty) -> Scenario:
    """The scenario of run ``seed`` of ``plan`` under ``unc`` (see the module docstring)."""
    horizon = unc.horizon_factor * max(plan.ttc_s, 1.0)
    out: list[Contingency] = []
    for rig in sorted(r.id for r in instance.rigs):
        if unc.stop_rate > 0:
            rng = _rng(seed, "stops", rig)
            t = 0.0
            k = 0
            while True:
                t += float(rng.exponential(3600.0 / unc.stop_rate))
                if t >= horizon:
                    break
                secs = _lognormal(unc.stop_mean_s, unc.stop_cv, seed, "stop-s", rig, str(k))
                out.append(Stop(rig, round(t, 3), round(secs, 3)))
                k += 1
        if unc.breakdown_rate > 0:
            t0, t1 = _work_span(plan, rig)
            tb = t0 + float(_rng(seed, "breakdown", rig).exponential(3600.0 / unc.breakdown_rate))
            if tb < t1:
                out.append(Breakdown(rig, round(tb, 3)))
    return Scenario(ScenarioDurations(seed, 0.0, unc.drill_cv, unc.tram_cv), tuple(out))
