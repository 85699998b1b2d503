"""Robust TTC: many simulated runs of each plan under drawn contingencies, and their statistics.

- :mod:`.scenarios`: the distributions (:class:`~.scenarios.Uncertainty`) and one run's draw;
- :mod:`.run`: one run as a self-contained work item -> a plain-data record (verified);
- :mod:`.sweep`: every run of an analysis fanned out (:mod:`dp3_cp.fanout`), grouped per plan;
- :mod:`.stats`: nominal TTC, mean, P50 / P90 / P99, re-plan share, idle shares, the critical rig.

The command is ``dp3 robust`` (:mod:`dp3_cp.cli.robust`); docs/ROBUST.md tells the whole story.
"""
