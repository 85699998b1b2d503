"""Pictures of benches, plans, motions, schedules and runs (matplotlib).

Every function takes ``ax=None`` (a new figure when None) and returns the Axes;
the algorithms never import this package.
"""
from .bench import plot_instance, plot_plan, rig_colours

__all__ = ["plot_instance", "plot_plan", "rig_colours"]
