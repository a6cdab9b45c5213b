"""A fixed-base robot arm loaded into Pinocchio: M(q), C(q, v), G(q) for any n.

The plant of Eq. (4) of Cai & Song (1994),

    M(q) qdd + C(q, qd) qd + G(q) = tau_appl + tau_fric,

with every term computed by Pinocchio: ``M`` by CRBA, ``C`` by
``computeCoriolisMatrix`` (the factorisation for which ``Mdot - 2C`` is skew, Eq. 13),
``G`` by ``computeGeneralizedGravity``, ``nle = C qd + G`` by RNEA.

Joints must have one degree of freedom (revolute, continuous, prismatic). Continuous
joints are loaded as unbounded revolute joints, so that ``q`` is always an angle and
``nq == nv``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from .catalog import RobotSource, locate
from ..exceptions import ParameterError, URDFError
from .urdf import build_model, prepared_urdf


class Robot:
    """A fixed-base arm with 1-DOF joints, its Pinocchio model and dynamics terms.

    Args:
        model: the Pinocchio model (not modified afterwards; never given attributes).
        name: short name for messages and file names.
        source: where the model came from (URDF path, mesh package folders).

    Use :meth:`load` (a path, a ``robots/`` stem or an example-robot-data name) or
    :meth:`from_urdf` rather than the constructor.
    """

    def __init__(self, model: pin.Model, name: str = "robot",
                 source: RobotSource | None = None) -> None:
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            if joint.nq != 1 or joint.nv != 1:
                raise URDFError(
                    f"{name}: joint '{model.names[jid]}' ({joint.shortname()}) has "
                    f"nq={joint.nq}, nv={joint.nv}; stickslip simulates fixed-base arms "
                    "with 1-DOF joints (revolute, continuous, prismatic)"
                )
        if model.nv == 0:
            raise URDFError(f"{name}: the model has no moving joints")
        self.model = model
        self.data = model.createData()
        self.name = name
        self.source = source

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, spec: str | os.PathLike, *, gravity: Sequence[float] | None = None,
             base_dir: Path | None = None) -> Robot:
        """Load from a URDF path, a ``robots/`` file stem, or an example-robot-data name.

        Args:
            spec: ``"path/to/arm.urdf"``, ``"cai_song_2link"`` or ``"ur5"``.
            gravity: gravity vector in the world frame [m/s^2], default ``(0, 0, -9.81)``.
            base_dir: folder that relative paths are taken from (the scenario's folder).
        """
        source = locate(spec, base_dir)
        return cls.from_urdf(source.urdf, gravity=gravity, name=source.name, source=source)

    @classmethod
    def from_urdf(cls, path: str | os.PathLike, *, gravity: Sequence[float] | None = None,
                  name: str | None = None, source: RobotSource | None = None) -> Robot:
        """Build from a URDF file (continuous joints become unbounded revolute joints)."""
        path = Path(path)
        if source is None:
            source = locate(path)
        model = build_model(prepared_urdf(path), path)
        robot = cls(model, name or path.stem, source)
        robot.check_inertia(where=str(path))
        if gravity is not None:
            robot.set_gravity(gravity)
        return robot

    def check_inertia(self, q: np.ndarray | None = None, where: str | None = None) -> None:
        """Raise :class:`URDFError` if ``M(q)`` (default: q = 0) is not positive definite,
        naming the joints that move no mass or inertia."""
        q = self.neutral() if q is None else q
        M = self.M(q)
        try:
            if not np.all(np.isfinite(M)):
                raise np.linalg.LinAlgError
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            diag = np.diag(M)
            weak = [self.joint_names[i] for i in np.flatnonzero(
                ~(diag > 1e-12 * max(1.0, float(np.nanmax(np.abs(diag))))))]
            culprit = (f"joint(s) {', '.join(repr(j) for j in weak)} move no mass or inertia; "
                       if weak else "")
            raise URDFError(
                f"{where or self.name}: the inertia matrix M(q) is not positive definite at "
                f"q = {np.round(q, 6).tolist()}: {culprit}check the <inertial> elements "
                "(mass and inertia) of the links"
            ) from None

    def set_gravity(self, gravity: Sequence[float]) -> None:
        """Set the gravity vector [m/s^2] in the world frame, shape (3,)."""
        from ..params import as_float_array

        g = as_float_array("robot", "gravity", gravity)
        if g.shape != (3,):
            raise ParameterError(f"robot: 'gravity' must be 3 numbers (x, y, z) [m/s^2], "
                                 f"got {gravity!r}")
        self.model.gravity.linear = g

    def copy(self) -> Robot:
        """An independent robot (own model and data), e.g. to perturb as a nominal model."""
        return Robot(self.model.copy(), self.name, self.source)

    def with_joint_masses(self, masses: Sequence[float] | np.ndarray) -> Robot:
        """A copy whose body on joint ``i`` has mass ``masses[i]`` [kg].

        Each body's centre of mass is kept and its rotational inertia scaled with its
        mass, as when the density of a link is mis-estimated (Case 2 of the paper:
        6 kg and 3 kg nominal for links of 4 kg and 2 kg).
        """
        masses = np.asarray(masses, dtype=float)
        if masses.shape != (self.nv,) or np.any(masses <= 0) or not np.all(np.isfinite(masses)):
            raise ParameterError(
                f"{self.name}: joint masses must be {self.nv} positive numbers "
                f"({', '.join(self.joint_names)}), got {masses.tolist()}"
            )
        robot = self.copy()
        for jid in range(1, robot.model.njoints):
            inertia = robot.model.inertias[jid]
            scale = masses[robot.model.joints[jid].idx_v] / inertia.mass
            robot.model.inertias[jid] = pin.Inertia(
                inertia.mass * scale, inertia.lever.copy(), inertia.inertia * scale
            )
        return robot

    # --------------------------------------------------------------- properties
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the moving joints, in velocity order."""
        order = sorted(range(1, self.model.njoints), key=lambda j: self.model.joints[j].idx_v)
        return tuple(self.model.names[j] for j in order)

    @property
    def gravity(self) -> np.ndarray:
        return self.model.gravity.linear.copy()

    @property
    def joint_masses(self) -> np.ndarray:
        """Mass of the body carried by each joint [kg], shape (nv,)."""
        out = np.zeros(self.nv)
        for jid in range(1, self.model.njoints):
            out[self.model.joints[jid].idx_v] = self.model.inertias[jid].mass
        return out

    @property
    def urdf_friction(self) -> np.ndarray:
        """Coulomb friction of each joint from URDF ``<dynamics friction=...>`` [N·m], (nv,)."""
        return np.array(self.model.friction, dtype=float)

    @property
    def urdf_damping(self) -> np.ndarray:
        """Viscous damping from URDF ``<dynamics damping=...>`` [N·m·s/rad], (nv,)."""
        return np.array(self.model.damping, dtype=float)

    def neutral(self) -> np.ndarray:
        """The zero configuration, shape (nq,)."""
        return pin.neutral(self.model)

    # ----------------------------------------------------------------- dynamics
    def M(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix (CRBA), symmetric, shape (nv, nv)."""
        return self._symmetric(pin.crba(self.model, self.data, q))

    def Minv(self, q: np.ndarray) -> np.ndarray:
        """Inverse of the inertia matrix (Pinocchio's computeMinverse), shape (nv, nv)."""
        return self._symmetric(pin.computeMinverse(self.model, self.data, q))

    def _symmetric(self, upper: np.ndarray) -> np.ndarray:
        """A symmetric copy of a matrix of which Pinocchio filled the upper triangle."""
        full = upper.copy()
        full[self._lower] = full.T[self._lower]
        return full

    @cached_property
    def _lower(self) -> tuple[np.ndarray, np.ndarray]:
        return np.tril_indices(self.nv, -1)

    def C(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal matrix with ``Mdot - 2C`` skew, shape (nv, nv)."""
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def G(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity torques [N·m], shape (nv,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def nle(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Nonlinear effects ``C(q, v) v + G(q)`` [N·m], shape (nv,)."""
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics ``M a + C v + G`` [N·m], shape (nv,)."""
        return pin.rnea(self.model, self.data, q, v, a).copy()

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics ``M^-1 (tau - C v - G)`` [rad/s^2], shape (nv,)."""
        return pin.aba(self.model, self.data, q, v, tau).copy()

    def terms(self, q: np.ndarray, v: np.ndarray) -> Terms:
        """A per-step cache of this robot's dynamics terms at ``(q, v)``."""
        return Terms(self, q, v)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nv={self.nv})"


class Terms:
    """Dynamics terms of one robot at one state, each computed at most once.

    The simulator builds one per evaluation and hands it to the controller and the
    stick/slip resolution, so that Pinocchio runs once per quantity and step.

    Attributes:
        robot: the robot these terms belong to.
        q: joint positions, shape (nq,).
        v: joint velocities, shape (nv,).
    """

    __slots__ = ("robot", "q", "v", "_M", "_G", "_nle", "_C")

    def __init__(self, robot: Robot, q: np.ndarray, v: np.ndarray) -> None:
        self.robot, self.q, self.v = robot, q, v
        self._M = self._G = self._nle = self._C = None

    @property
    def M(self) -> np.ndarray:
        if self._M is None:
            self._M = self.robot.M(self.q)
        return self._M

    @property
    def G(self) -> np.ndarray:
        if self._G is None:
            self._G = self.robot.G(self.q)
        return self._G

    @property
    def nle(self) -> np.ndarray:
        if self._nle is None:
            self._nle = self.robot.nle(self.q, self.v)
        return self._nle

    @property
    def C(self) -> np.ndarray:
        if self._C is None:
            self._C = self.robot.C(self.q, self.v)
        return self._C

    def for_robot(self, robot: Robot) -> Terms:
        """These terms if ``robot`` is this robot, else fresh terms of ``robot`` (nominal)."""
        return self if robot is self.robot else Terms(robot, self.q, self.v)
