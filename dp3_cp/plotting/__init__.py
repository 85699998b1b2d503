"""Pictures of benches, plans, motions, schedules and runs (matplotlib).

Every function takes ``ax=None`` (a new figure when None) and returns the Axes;
the algorithms never import this package.
"""
