"""The gravity regressor of Appendix A, Eq. (A1): ``G(q) = Phi(q) Psi`` for any arm.

``Phi`` comes from Pinocchio's joint-torque regressor at ``v = a = 0``, keeping each
body's mass and first moment and reducing them to an identifiable (base) set by column
selection, so that ``Phi`` has full column rank over configurations. The paper's own
planar form (Eq. A3) is :mod:`.planar`; the estimate itself is :mod:`.gravity`.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..robot import Robot
from ..robot.limits import sample_configurations

_STATIC = ("mx", "my", "mz", "m")  # preferred order of a body's static parameters
_PIN_COLUMN = {"m": 0, "mx": 1, "my": 2, "mz": 3}  # Pinocchio's dynamic-parameter order


class GravityRegressor:
    """``G(q) = Phi(q) Psi`` (Eq. A1) with an identifiable parameter set ``Psi`` [N·m].

    Columns are Pinocchio's torque regressor at ``v = a = 0`` for each body's first
    moments ``m c_x, m c_y, m c_z`` and mass ``m`` (in that order of preference),
    divided by ``|g|`` so that ``Psi`` carries ``g`` as in Eq. (A2). Columns that are
    zero or linear combinations of earlier ones over random configurations are
    dropped; their parameters fold into the kept ones (``Psi = g (pi_b + K pi_d)``).
    Only the kinematics and the gravity vector of ``robot`` are used, never its masses.

    Args:
        robot: the arm whose kinematics define ``Phi``.
        n_samples: random configurations used to find the base set.
        seed: their seed.
    """

    def __init__(self, robot: Robot, n_samples: int = 64, seed: int = 12345) -> None:
        self.model = robot.model
        self.robot = robot  # its regressor accounts for mimic joints
        self.nv = robot.nv
        self.g0 = float(np.linalg.norm(robot.gravity))
        if self.g0 == 0.0:
            raise ParameterError(f"{robot.name}: gravity is zero, there is no G(q) to estimate")
        bodies = range(1, self.model.njoints)
        self.columns = [10 * (j - 1) + _PIN_COLUMN[k] for j in bodies for k in _STATIC]
        labels = self._labels()
        qs = sample_configurations(robot, n_samples, np.random.default_rng(seed))
        W = np.vstack([self._static(q) for q in qs])
        self.base, dependent = _independent_columns(W)
        if not self.base:
            raise ParameterError(f"{robot.name}: gravity acts on none of its joints (G(q) = 0 "
                                 "for every q), there is nothing to estimate")
        self.K = np.linalg.lstsq(W[:, self.base], W[:, dependent], rcond=None)[0]
        self.K[np.abs(self.K) < 1e-9 * (1.0 + np.max(np.abs(self.K), initial=0.0))] = 0.0
        self.dependent = dependent
        self.names = tuple(_combination(labels, b, dependent, self.K[k])
                           for k, b in enumerate(self.base))

    @property
    def n_parameters(self) -> int:
        """``r``, the size of ``Psi``."""
        return len(self.base)

    def _labels(self) -> list[str]:
        """What each column of :meth:`_static` multiplies (before the base reduction)."""
        return [f"{k}({self.model.names[j]})" for j in range(1, self.model.njoints)
                for k in _STATIC]

    def _static(self, q: np.ndarray) -> np.ndarray:
        zero = np.zeros(self.nv)
        Y = self.robot.torque_regressor(q, zero, zero).reshape(self.nv, -1)
        return Y[:, self.columns] / self.g0

    def _dynamic_parameters(self, robot: Robot) -> np.ndarray:
        """``robot``'s values of the columns of :meth:`_static`, before the reduction."""
        return np.concatenate([robot.model.inertias[j].toDynamicParameters()
                               for j in range(1, robot.model.njoints)])[self.columns]

    def Phi(self, q: np.ndarray) -> np.ndarray:
        """The regressor at ``q`` (nv,): shape (nv, r); units m (mass columns) or 1."""
        return self._static(q)[:, self.base]

    def parameters(self, robot: Robot) -> np.ndarray:
        """``Psi`` of ``robot``'s own inertias (the truth, for checking an estimate), (r,)."""
        pi = self._dynamic_parameters(robot)
        return self.g0 * (pi[self.base] + self.K @ pi[self.dependent])


def _independent_columns(W: np.ndarray, rtol: float = 1e-8) -> tuple[list[int], list[int]]:
    """Columns of ``W`` kept in order when each adds rank; the rest are dependent."""
    tol = rtol * max(np.linalg.norm(W, axis=0).max(), 1e-300)
    base: list[int] = []
    dependent: list[int] = []
    Q = np.zeros((W.shape[0], 0))
    for j in range(W.shape[1]):
        residual = W[:, j] - Q @ (Q.T @ W[:, j])
        residual -= Q @ (Q.T @ residual)  # second pass keeps Q orthonormal
        norm = np.linalg.norm(residual)
        if norm > tol:
            base.append(j)
            Q = np.column_stack([Q, residual / norm])
        else:
            dependent.append(j)
    return base, dependent


def _combination(labels: list[str], base: int, dependent: list[int], k: np.ndarray) -> str:
    """``"g (mx(j1) +0.5 m(j2))"``: a base parameter and the dependent ones folded in."""
    folded = [f"{c:+.6g} {labels[d]}" for d, c in zip(dependent, k, strict=True) if c != 0]
    terms = [labels[base]] + folded
    return "g (" + " ".join(terms) + ")"
