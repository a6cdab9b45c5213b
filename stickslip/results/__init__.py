"""What a run produces: trajectories, their metrics and summaries, atomic file output.

:class:`Trajectory` (one run, time-major) and :class:`BatchTrajectory` (B copies) save
and load themselves; :mod:`.metrics` holds pure functions of a trajectory and
:mod:`.summary` turns them into ``summary.json``'s dictionary.
"""

from .batch_trajectory import BatchTrajectory
from .trajectory import EVENT_KINDS, Event, EventKind, Trajectory

__all__ = ["EVENT_KINDS", "BatchTrajectory", "Event", "EventKind", "Trajectory"]
