"""Appendix A as printed: the paper's ``Phi`` of Eq. (A3) for planar arms.

The paper's example (Eqs. A2-A3) has one parameter per link, ``psi_i = g (m_i c_i +
(sum of the masses beyond link i) l_i)``, and

    Phi_ij(q) = cos(theta_j(q))  for j >= i,  0 otherwise,

``theta_j`` the angle of link ``j`` in the plane: an ``n x n`` upper-triangular matrix, so
ONE configuration where it is nonsingular gives ``Psi`` (Eq. A4). That form holds for a
*planar* arm, i.e.

1. every joint is revolute, in a serial chain, with all axes parallel;
2. gravity is perpendicular to the axes (the arm moves in a vertical plane);
3. each body's centre of mass lies on its link's line: the line, in the plane, from its
   joint through the next joint (for the last body: through its centre of mass).

Offsets along the joint axes do not change ``G`` (a force perpendicular to an axis has no
torque about it from an offset along it); an in-plane offset across the link line does:
it adds a ``sin`` term, a second parameter per link, which is what the generalised
:class:`~stickslip.identification.gravity.GravityRegressor` keeps (the ``mz`` columns of
the two-link arm) and why it needs at least two configurations. Conditions 1-2 are
kinematic and checked (:func:`planar_violation`). Condition 3 is a property of the masses,
which an estimation does not know: it is read from the model's inertials (a URDF whose
centres of mass sit on the link lines, like ``cai_song_2link``), or asserted by the user
(``on_link_line = true``, with a warning saying what is assumed).
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin

from ..exceptions import ParameterError, StickslipWarning
from ..robot import Robot
from .regressor import GravityRegressor

_TOL = 1e-9


def planar_violation(robot: Robot) -> str | None:
    """Why ``robot`` is not a planar arm in a vertical plane (conditions 1-2), or None."""
    model = robot.model
    if model.nq != model.nv or model.njoints - 1 != model.nv:
        return "it has joints with more than one degree of freedom or a free-flyer"
    data = model.createData()
    q0 = pin.neutral(model)
    pin.computeJointJacobians(model, data, q0)
    axes = []
    for j in range(1, model.njoints):
        if model.parents[j] != j - 1:
            return f"joint '{model.names[j]}' is not in a serial chain"
        J = pin.getJointJacobian(model, data, j, pin.WORLD)[:, model.idx_vs[j]]
        if np.linalg.norm(J[3:]) < 0.5:
            return f"joint '{model.names[j]}' is not revolute"
        axes.append(J[3:] / np.linalg.norm(J[3:]))
    a = axes[0]
    for j, axis in enumerate(axes[1:], start=2):
        if np.linalg.norm(np.cross(a, axis)) > _TOL:
            return f"the axis of joint '{model.names[j]}' is not parallel to the first joint's"
    g = robot.gravity
    if abs(a @ g) > _TOL * np.linalg.norm(g):
        return "gravity is not perpendicular to the joint axes (the arm is not in a vertical plane)"
    return None


class PlanarGravityRegressor(GravityRegressor):
    """Eq. (A3)'s ``Phi`` for a planar arm: one first moment per body, along its link line.

    The columns are Pinocchio's gravity regressor columns of each body's first moment
    projected on the body's link-line direction ``d_j``, and its mass; the base reduction
    of :class:`GravityRegressor` then folds each body's mass into the previous body's
    moment (``g (mx(joint1) +0.5 m(joint2))`` for the two-link arm), leaving ``nv``
    parameters and the paper's ``Phi``.

    Args:
        robot: the arm whose kinematics (and, for condition 3, inertials) define ``Phi``.
        on_link_line: None to check condition 3 on ``robot``'s centres of mass (an error
            naming the body if one is off its line); True to assume it (a warning).

    Raises:
        ParameterError: the arm is not planar, or a centre of mass is off its link line.
    """

    def __init__(self, robot: Robot, on_link_line: bool | None = None, n_samples: int = 64,
                 seed: int = 12345) -> None:
        why = planar_violation(robot)
        if why:
            raise ParameterError(f"{robot.name}: Appendix A's planar form (Eq. A3) needs a "
                                 f"planar arm, but {why}; use the generalised solve (form = "
                                 "'general')")
        model = robot.model
        data = model.createData()
        pin.computeJointJacobians(model, data, pin.neutral(model))
        self.directions, off_line = [], []
        for j in range(1, model.njoints):
            axis = pin.getJointJacobian(model, data, j, pin.LOCAL)[3:, model.idx_vs[j]]
            axis = axis / np.linalg.norm(axis)
            lever = model.inertias[j].lever
            ahead = (model.jointPlacements[j + 1].translation if j + 1 < model.njoints
                     else lever)
            d = ahead - (ahead @ axis) * axis
            if np.linalg.norm(d) < _TOL:  # no next joint and no lever: any in-plane line
                d = np.cross(axis, np.eye(3)[int(np.argmin(np.abs(axis)))])
            d = d / np.linalg.norm(d)
            across = lever - (lever @ axis) * axis - (lever @ d) * d
            if np.linalg.norm(across) > _TOL * (1.0 + np.linalg.norm(lever)):
                off_line.append(f"'{model.names[j]}' ({np.linalg.norm(across):.3g} m)")
            self.directions.append(d)
        if off_line and on_link_line is not True:
            raise ParameterError(
                f"{robot.name}: the centre of mass of the bodies of {', '.join(off_line)} is "
                "off the link line, so G has a sin term per body that Eq. (A3) leaves out; "
                "use the generalised solve (form = 'general'), or assert on_link_line = true")
        if on_link_line is True:
            warnings.warn(f"{robot.name}: Appendix A's planar form assumes every body's centre "
                          "of mass on its link line (no in-plane offset across it); an offset "
                          "would bias the estimate of G", StickslipWarning, stacklevel=2)
        super().__init__(robot, n_samples=n_samples, seed=seed)

    def _labels(self) -> list[str]:
        return [f"{k}({self.model.names[j]})" for j in range(1, self.model.njoints)
                for k in ("m c.d", "m")]

    def _static(self, q: np.ndarray) -> np.ndarray:
        Y = super()._static(q)  # per body: mx, my, mz, m  (GravityRegressor's order)
        cols = []
        for b, d in enumerate(self.directions):
            cols.append(Y[:, 4 * b:4 * b + 3] @ d)
            cols.append(Y[:, 4 * b + 3])
        return np.column_stack(cols)

    def _dynamic_parameters(self, robot: Robot) -> np.ndarray:
        pi = super()._dynamic_parameters(robot)
        out = []
        for b, d in enumerate(self.directions):
            out.extend([pi[4 * b:4 * b + 3] @ d, pi[4 * b + 3]])
        return np.array(out)
