"""The plant: a fixed-base arm loaded from URDF into Pinocchio, and where robots come from.

:class:`Robot` gives M, C, G (and aba, rnea) for any n; :mod:`.urdf` checks and prepares
the file; :mod:`.catalog` finds a robot by path, by the stem of a shipped URDF or by an
example-robot-data name; :mod:`.chain` generates n-link chains for scaling studies.
"""

from .catalog import RobotSource, locate
from .robot import Robot, Terms

__all__ = ["Robot", "RobotSource", "Terms", "locate"]
