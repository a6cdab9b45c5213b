"""Friction read from the URDF: ``<dynamics friction="..." damping="..."/>``."""

from __future__ import annotations

from .coulomb import CoulombViscous


class UrdfFriction(CoulombViscous):
    """Coulomb + viscous friction with the URDF's values (Pinocchio's ``model.friction``
    as the Coulomb level and breakaway, ``model.damping`` as the viscous coefficient).

    Build it with :meth:`from_robot`; a scenario asks for it with ``model = "urdf"``.
    """

    name = "urdf"

    @classmethod
    def from_robot(cls, robot) -> UrdfFriction:  # robot: stickslip.Robot
        return cls(a=robot.urdf_friction, b=robot.urdf_damping)
