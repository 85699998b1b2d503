"""Errors of the simple temporal network."""
from __future__ import annotations


class InconsistentError(Exception):
    """A change would make the network inconsistent (a negative cycle in its distance graph).

    ``cycle`` holds the labels of the constraints on one negative cycle, in cycle
    order; ``constraint_ids`` their ids (``None`` for the refused constraint, which
    never got one); ``weight`` the cycle's total weight (s, negative). The network
    that raised it is unchanged.
    """

    def __init__(self, cycle: list[str], constraint_ids: list[int | None], weight: float):
        self.cycle: tuple[str, ...] = tuple(cycle)
        self.constraint_ids: tuple[int | None, ...] = tuple(constraint_ids)
        self.weight = float(weight)
        super().__init__(f"inconsistent temporal constraints (negative cycle of {self.weight:g} s): "
                         + "; ".join(self.cycle))
