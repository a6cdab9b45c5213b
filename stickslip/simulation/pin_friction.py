"""Pinocchio's iterative constraint solvers (PGS, ADMM) as the ``timestep`` friction solve.

The boxed joints' problem of :func:`~.stiction.solve_box_lcp`, ``w = W f + c`` with
``W = dt M^-1`` and ``|f_i| <= tau_max_i``, is posed to Pinocchio 4 at impulse level:
a ``JointFrictionConstraintModel`` on the boxed joints, impulses ``lam = dt f``, the
Delassus operator ``G = (M^-1)_AA`` (unscaled), drift ``g = c`` (the free velocity)
and the box ``|lam_i| <= dt tau_max_i`` (``setTimeStep(dt)`` scales Pinocchio's
force bounds). The solvers iterate to ``solver_tol`` (velocity units, rad/s), so the
held joints' velocities come out near, not at, zero; the simulator then sets them to
zero, which leaves a momentum residual of the size of that error
(``stickslip bench`` measures it against the exact solve). Cold-started each call.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import SimulationError


class PinocchioBoxSolver:
    """Solves the boxed joints' friction with ``pin.PGSConstraintSolver`` or ``ADMM``.

    Args:
        model: the plant's Pinocchio model (joint ids for the constraint).
        kind: ``"pgs"`` or ``"admm"``.
        dt: the step [s].
        tol: absolute and relative feasibility/complementarity tolerance [rad/s].
        max_iter: iteration limit.
    """

    def __init__(self, model: pin.Model, kind: str, dt: float, tol: float = 1e-12,
                 max_iter: int = 1000) -> None:
        self.model, self.kind, self.dt = model, kind, dt
        self.joint_of_dof = {model.joints[j].idx_v: j for j in range(1, model.njoints)}
        self.settings = pin.PGSSolverSettings() if kind == "pgs" else pin.ADMMSolverSettings()
        for name in ("absolute_feasibility_tol", "relative_feasibility_tol",
                     "absolute_complementarity_tol", "relative_complementarity_tol"):
            setattr(self.settings, name, tol)
        self.settings.max_iterations = int(max_iter)
        self._cache: dict[int, tuple] = {}
        self.iterations = 0

    def _solver(self, n: int) -> tuple:
        if n not in self._cache:
            if self.kind == "pgs":
                self._cache[n] = (pin.PGSConstraintSolver(n), pin.PGSSolverResult())
            else:
                self._cache[n] = (pin.ADMMConstraintSolver(n), pin.ADMMSolverResult())
        return self._cache[n]

    def _constraint(self, active: np.ndarray, bound: np.ndarray) -> tuple:
        """The friction constraint on the boxed joints, with their bounds (built per call:
        Pinocchio fixes the impulse box when the model is built and its time step set)."""
        full = np.zeros(self.model.nv)
        full[active] = bound
        joints = sorted(self.joint_of_dof[int(i)] for i in active)
        if [self.model.joints[j].idx_v for j in joints] != [int(i) for i in active]:
            raise SimulationError("pgs/admm friction solve: the model's joint order differs "
                                  "from its velocity order; use friction_solver = 'exact'")
        jf = pin.JointFrictionConstraintModel(self.model, joints, -full, full)
        jf.setTimeStep(self.dt)
        models = pin.StdVec_ConstraintModel()
        models.append(pin.ConstraintModel(jf))
        datas = pin.StdVec_ConstraintData()
        datas.append(models[0].createData())
        return models, datas

    def solve(self, Minv_AA: np.ndarray, c: np.ndarray, bound: np.ndarray,
              active: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Friction ``f``, velocity ``w = c + dt Minv_AA f`` and held mask of the boxed joints.

        Args:
            Minv_AA: ``M^-1`` restricted to the boxed joints, (n, n).
            c: their velocity without friction [rad/s], (n,).
            bound: their breakaway bounds [N·m], (n,).
            active: their indices (velocity order), (n,).
        """
        models, datas = self._constraint(active, bound)
        solver, result = self._solver(len(active))
        G = pin.DelassusOperatorDense(np.ascontiguousarray(Minv_AA))
        result.clearConstraintImpulseGuess()
        result.clearConstraintVelocityGuess()
        solver.solve(G, np.ascontiguousarray(c), models, datas, self.settings, result)
        self.iterations = int(result.iterations)
        f = np.clip(np.array(result.retrieveConstraintImpulses()) / self.dt, -bound, bound)
        w = c + self.dt * Minv_AA @ f
        held = (np.abs(f) < bound * (1.0 - 1e-9)) & (bound > 0.0)
        return f, w, held
