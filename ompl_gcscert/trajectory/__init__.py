"""Trajectory layer: certified, time-optimal trajectories along planner answers.

:func:`~ompl_gcscert.trajectory.timing.time_parameterize` blends the corners of a certified path
as far as the curve certificate allows (:mod:`~ompl_gcscert.trajectory.curve`), times the curve
with toppra, and returns a :class:`~ompl_gcscert.trajectory.trajectory.Trajectory` with exports.
"""
