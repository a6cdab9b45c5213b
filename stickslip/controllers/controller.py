"""The controller base class: ``tau = compute(t, q, v, ref, terms)``.

A controller is bound to the plant robot once (:meth:`Controller.bind`); it may carry
its own *nominal* model (another :class:`~stickslip.robot.robot.Robot`, e.g. with wrong link
masses) whose terms it reads through ``terms.for_robot(self.model)``. Inputs broadcast
over a leading batch axis ``(B, nv)``, and so do per-copy parameters.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..params import Param, check_joint_shape, resolve_params
from ..reference import RefSample
from ..robot import Robot, Terms


class Controller:
    """Base class of joint-torque controllers.

    Subclasses set ``name`` and ``params`` and implement :meth:`compute`. Parameters
    are validated once in the constructor; their values are in ``self.p``.

    Class attributes:
        n_state: internal states per joint (an integrator); integrated by the simulator.
        uses_gravity: the torque includes a gravity term, read through :meth:`gravity`
            (so a ``gravity_model`` such as the Appendix A estimate changes it).
        continuous: the torque is a continuous function of the state. A switching law
            (a relay on ``sgn(e)``) is not: the ``event`` method, which integrates the
            controller continuously, refuses it unless ``control_dt`` samples it.
    """

    name: ClassVar[str] = ""
    params: ClassVar[tuple[Param, ...]] = ()
    n_state: ClassVar[int] = 0
    uses_gravity: ClassVar[bool] = False
    continuous: ClassVar[bool] = True

    def __init__(self, **values: Any) -> None:
        from types import SimpleNamespace

        self.values = resolve_params(f"controller '{self.name}'", self.params, values)
        self.p = SimpleNamespace(**self.values)
        self.model: Robot | None = None
        self.gravity_model: Any = None

    def bind(self, robot: Robot, model: Robot | None = None) -> None:
        """Attach to the plant; ``model`` is the controller's nominal model (default: plant)."""
        check_joint_shape(f"controller '{self.name}'", self.values, self.params, robot.nv,
                          robot.joint_names)
        self.model = model if model is not None else robot

    def initial_state(self, nv: int) -> np.ndarray:
        return np.zeros(self.n_state * nv)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        """Joint torques [N·m], shape of ``v``.

        Args:
            t: time [s].
            q, v: joint positions and velocities, shape (nv,) or (B, nv).
            ref: the reference at ``t``.
            terms: the plant's dynamics terms at ``(q, v)`` (use ``terms.for_robot``).
            state: the controller's internal state, if ``n_state > 0``.
        """
        raise NotImplementedError

    def state_derivative(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample,
                         state: np.ndarray) -> np.ndarray:
        """Time derivative of the internal state (only for ``n_state > 0``)."""
        return np.zeros_like(state)

    def model_terms(self, terms: Terms) -> Terms:
        """The controller's own model terms at the state of ``terms``."""
        return terms if self.model is None else terms.for_robot(self.model)

    def gravity(self, terms: Terms) -> np.ndarray:
        """The gravity torque the controller compensates [N·m].

        From ``gravity_model`` (any object with ``G(q)``, e.g. an estimate from
        Appendix A) when one is set, else from the controller's model.
        """
        if self.gravity_model is not None:
            return self.gravity_model.G(terms.q)
        return self.model_terms(terms).G

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v!r}" for k, v in self.values.items() if v is not None)
        return f"{type(self).__name__}({shown})"
