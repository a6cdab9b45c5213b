"""Sweeps: a scenario run over a grid of values, one row of metrics per point.

:func:`sweep` is the entry point (``stickslip sweep`` on the command line); the grid
and its syntax are in :mod:`.grid`, the table's columns in :mod:`.table`, the output
folder and resuming in :mod:`.store`, the engines in :mod:`.engine`.
"""

from .axis_syntax import parse_axes, parse_axis
from .engines import ENGINES, batch_reason
from .grid import Axis, Grid
from .sweep import sweep
from .table import METRIC_KEYS, SweepResult

__all__ = ["Axis", "ENGINES", "Grid", "METRIC_KEYS", "SweepResult", "batch_reason",
           "parse_axes", "parse_axis", "sweep"]
