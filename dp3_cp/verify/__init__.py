"""The plan verifier: ``verify(instance, plan)`` checks every rule of docs/RULES.md.

It trusts no solver state: footprints, piles and timings are re-derived from
the instance and the plan alone. The checks are split by kind: structure and
times (:mod:`.structure`), path kinematics (:mod:`.paths`), and space-time
rules on dense instants (:mod:`.spacetime`).
"""
from __future__ import annotations

from ..instance import Instance
from ..plan import Plan
from .paths import check_paths
from .spacetime import check_spacetime
from .structure import check_structure
from .violation import RULE_IDS, Collector, Violation

__all__ = ["verify", "Violation", "RULE_IDS"]


def verify(instance: Instance, plan: Plan) -> list[Violation]:
    """All violations of the rules of docs/RULES.md by ``plan`` on ``instance`` (empty: valid).

    Order is stable: structure and times, then paths (per rig and leg), then
    geofence, obstacles, piles and rig overlap. Repeats of one rule on one leg
    are folded into the first with a count (``Violation.repeats``).
    """
    col = Collector()
    analysis = check_structure(instance, plan, col)
    check_paths(instance, analysis, plan.executed, col)
    check_spacetime(instance, analysis, col)
    return col.violations()
