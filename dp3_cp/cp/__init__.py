"""The CP-SAT planner: allocation, sequencing, headings, schedule and coordination in one
CP-SAT model, made exact by a lazy motion loop (see :mod:`.solve`, :mod:`.model`, :mod:`.lazy`).

Modules: :mod:`.scaling` (the time unit), :mod:`.arcs` (oracle transitions as options),
:mod:`.space` (footprint overlaps), :mod:`.model` (one ``add_<family>`` per constraint
family), :mod:`.bounds` (the lower bound and its relaxation), :mod:`.construct` (row-sweep
hint), :mod:`.solution` (reading solutions back), :mod:`.conflicts` (space-time conflicts as
cuts), :mod:`.lazy` (the loop), :mod:`.solve` (``solve_cp``).
"""
from .solve import solve_cp

__all__ = ["solve_cp"]
