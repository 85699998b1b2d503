"""Simple temporal networks: the incremental :class:`STN` and its all-pairs reference.

>>> from dp3_cp.stn import STN
>>> stn = STN()
>>> a, b = stn.add_point("a"), stn.add_point("b")
>>> c = stn.add_constraint(a, b, 5.0)          # b at least 5 s after a
>>> stn.happened(a, 10.0)
>>> stn.earliest(b), stn.latest(b)
(15.0, inf)
"""
from .errors import InconsistentError
from .network import INF, ORIGIN, STN, TOL, Constraint

__all__ = ["STN", "InconsistentError", "Constraint", "ORIGIN", "INF", "TOL"]
