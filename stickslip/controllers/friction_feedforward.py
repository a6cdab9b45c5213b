"""Model-based friction cancellation with a friction model the controller believes."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..exceptions import ParameterError, StickslipError
from ..friction import FRICTION_MODELS, Friction, StatefulFriction, make_friction
from ..params import Param
from ..reference import RefSample
from ..robot import Robot, Terms
from .controller import Controller

VELOCITY_SOURCES = ("measured", "desired")


class FrictionFeedforward(Controller):
    """PD + gravity + cancellation of the slip friction the controller's model predicts:

        tau = G(q) - kp e - kv (v - qdot_d) + sgn(w) tau_slip^(q, w),

    with ``tau_slip^`` the slip magnitude of the controller's own friction model (which
    may differ from the plant's) and ``w = v`` (``velocity = "measured"``, feedback
    cancellation) or ``w = qdot_d`` (``"desired"``, feedforward along the reference).
    At ``w = 0`` nothing is added, so stiction is not compensated: with the plant's
    own model a moving joint behaves as if frictionless, and a joint at rest sticks
    while ``|G - tau_appl| <= tau_max`` as under plain PD + gravity.

    The model is the ``friction`` parameter: a :class:`~stickslip.friction.Friction`,
    or a table with the keys of a scenario's ``[friction]`` table
    (``{"model": "coulomb", "a": 0.5}``), validated by that model's own parameters; in
    a scenario, ``friction = "plant"`` gives it the plant's own model. Stateful models
    (LuGre) are refused: the controller has no bristle state.
    """

    name = "friction_feedforward"
    params = (
        Param("kp", doc="proportional gain [N·m/rad]"),
        Param("kv", doc="derivative gain [N·m·s/rad]"),
        Param("friction", kind="any",
              doc="the controller's friction model: a table {model = ..., params} or a Friction"),
        Param("velocity", default="measured", kind="str",
              doc="velocity the model is evaluated at: 'measured' (v) or 'desired' (qdot_d)"),
    )
    uses_gravity = True
    stiffness, damping = "kp", "kv"
    batches = True

    def __init__(self, **values: Any) -> None:
        super().__init__(**values)
        if self.p.velocity not in VELOCITY_SOURCES:
            raise ParameterError(f"controller '{self.name}': 'velocity' must be one of "
                                 f"{', '.join(VELOCITY_SOURCES)}, got {self.p.velocity!r}")
        self.spec = self.p.friction
        self.friction_model: Friction | None = None
        if not (isinstance(self.spec, Mapping) and self.spec.get("model") == "urdf"):
            self.friction_model = self._build(None)  # validate now; "urdf" needs the robot

    def _build(self, robot: Robot | None) -> Friction:
        owner = f"controller '{self.name}': 'friction'"
        spec = self.spec
        if isinstance(spec, Friction):
            friction = spec
        elif isinstance(spec, Mapping):
            params = dict(spec)
            model = params.pop("model", None)
            if not isinstance(model, str):
                raise ParameterError(f"{owner} needs 'model', one of "
                                     f"{', '.join(sorted(FRICTION_MODELS))}; got {model!r}")
            try:
                friction = make_friction(model, robot, **params)
            except StickslipError as exc:
                exc.args = (f"{owner}: {exc}",) + exc.args[1:]
                raise
        else:
            raise ParameterError(f"{owner} must be a table {{model = ..., parameters}} or a "
                                 f"Friction, got {spec!r}")
        if isinstance(friction, StatefulFriction):
            raise ParameterError(f"{owner}: '{friction.name}' has internal state; the "
                                 "controller can only cancel a static friction model")
        return friction

    def bind(self, robot: Robot, model: Robot | None = None) -> None:
        super().bind(robot, model)
        if self.friction_model is None:
            self.friction_model = self._build(robot)
        self.friction_model.bind(robot.nv, robot.joint_names)

    def compensation(self, q: np.ndarray, v: np.ndarray, ref: RefSample) -> np.ndarray:
        """``sgn(w) tau_slip^(q, w)`` [N·m]: the friction the model predicts, negated."""
        if self.friction_model is None:
            raise ParameterError(f"controller '{self.name}' is not bound to a robot yet")
        w = v if self.p.velocity == "measured" else np.broadcast_to(ref.v, np.shape(v))
        return np.sign(w) * self.friction_model.tau_slip(q, w)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        pd = -self.p.kp * (q - ref.q) - self.p.kv * (v - ref.v)
        return self.gravity(terms) + pd + self.compensation(q, v, ref)
