"""The plant: a fixed-base arm loaded from URDF or MJCF into Pinocchio, and where robots
come from.

:class:`Robot` gives M, C, G (and aba, rnea) for any n; :mod:`.urdf` and :mod:`.mjcf`
check and prepare the file, :mod:`.build` refuses floating bases and applies mimic and
locked joints (:mod:`.joints`), :mod:`.limits` holds the file's joint limits;
:mod:`.catalog` finds a robot by path, by the stem of a shipped URDF or by an
example-robot-data name; :mod:`.chain` generates n-link chains for scaling studies.
"""

from .catalog import RobotSource, locate
from .robot import Robot
from .terms import Terms

__all__ = ["Robot", "RobotSource", "Terms", "locate"]
