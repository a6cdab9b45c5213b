"""From an identification to a runnable scenario: a Cai-Song controller designed for it.

The plant of the scenario is the identified arm (its URDF as written by the run) with
the friction model that won on the hold-out part.

- ``regulator`` (Eqs. 6-8): ``tau_max`` is the breakaway estimate plus two standard
  uncertainties, times ``1 + margin`` (never below the fitted model's own bound);
  ``eps = tau_max / 2`` and ``alpha`` from
  :func:`~stickslip.controllers.regulator.design_regulator` for the requested ``q_max``
  (Eq. 8). ``stickslip run`` reports ``regulator.within_q_max`` in its summary.
- ``tracking`` (Eq. 35, bound B1): the controller's nominal model is the URDF's, and the
  beta's of Table V bound the identified-vs-nominal mismatch over the logged states,
  times ``1 + margin``: ``beta1 >= ||M - Mhat||``, ``beta2 >= ||C - Chat|| / ||qdot||``,
  ``beta3 >= ||G - Ghat||``, and ``xi1 = xi0 + xi_v ||qdot||`` bounds the friction's norm
  (``xi0`` from the breakaway bounds). The summary reports the sliding variable.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..controllers.regulator import design_regulator
from ..exceptions import ParameterError
from ..robot import Robot
from .pipeline import IdentificationResult

DESIGNS = ("regulator", "tracking")
BOUND_SAMPLES = 300  # logged states over which the tracking bounds are taken


def regulator_bound(result: IdentificationResult, margin: float) -> np.ndarray:
    """``tau_max`` a controller assumes [N·m], per joint (see the module docstring)."""
    est = np.array([result.breakaway[j].tau_max + 2.0 * result.breakaway[j].std
                    for j in result.joint_names])
    q = result.parts["holdout"].q[0]
    model_bound = np.asarray(result.friction.tau_max(q), dtype=float)
    return (1.0 + margin) * np.maximum(est, model_bound)


def tracking_bounds(result: IdentificationResult, plant: Robot, margin: float) -> dict:
    """Table V's ``beta1, beta2, beta3, xi0, xi_v`` for ``result.robot`` as the nominal
    model of ``plant``, over the logged states (both parts), times ``1 + margin``."""
    nominal = result.robot
    q = np.vstack([p.q for p in result.parts.values()])
    v = np.vstack([p.v for p in result.parts.values()])
    idx = np.linspace(0, len(q) - 1, min(BOUND_SAMPLES, len(q))).astype(int)
    b1 = b2 = b3 = xv = 0.0
    xi0 = float(np.linalg.norm(regulator_bound(result, 0.0)))
    for qi, vi in zip(q[idx], v[idx], strict=True):
        b1 = max(b1, np.linalg.norm(plant.M(qi) - nominal.M(qi), 2))
        speed = float(np.linalg.norm(vi))
        if speed > 1e-6:
            b2 = max(b2, np.linalg.norm(plant.C(qi, vi) - nominal.C(qi, vi), 2) / speed)
            slip = float(np.linalg.norm(result.friction.tau_slip(qi, vi)))
            xv = max(xv, (slip - xi0) / speed)
        b3 = max(b3, np.linalg.norm(plant.G(qi) - nominal.G(qi)))
    k = 1.0 + margin
    return dict(beta1=k * b1, beta2=k * b2, beta3=k * b3, xi0=k * xi0, xi_v=k * max(xv, 0.0))


def design_scenario(result: IdentificationResult, urdf: str | Path, *, kind: str = "regulator",
                    nominal_urdf: str | Path | None = None, q_max: float = 1e-2,
                    omega: float = 10.0, margin: float = 0.2, step: float = 0.1,
                    duration: float = 2.0, dt: float = 1e-3) -> str:
    """The TOML text of a scenario that runs the designed controller on the identified arm.

    Args:
        result: an identification with a robot.
        urdf: the identified arm's URDF; the scenario names it by its file name, so the
            scenario belongs in the same folder.
        kind: ``"regulator"`` or ``"tracking"``.
        nominal_urdf: ``tracking``: the nominal model's URDF (same folder).
        q_max: ``regulator``: requested bound on each joint's final error [rad] (Eq. 8).
        omega: bandwidth [rad/s]: ``kp = M_jj omega^2, kv = 2 M_jj omega`` (regulator),
            ``lam = omega / 2, kd = 2 M_jj omega`` (tracking), ``M`` at the start.
        margin: relative margin on every identified bound.
        step: regulator: the set-point's distance [rad]; tracking: the sinusoid's
            amplitude [rad], on every joint.
        duration: simulated time [s].
        dt: regulator: step of the ``timestep`` method [s] (its velocity-level stick/slip
            solve holds a stuck joint exactly; the event method is much slower on a
            7-joint arm). The tracking scenario uses the event method (LSODA): its loop
            is too stiff for a fixed step.
    """
    if kind not in DESIGNS:
        raise ParameterError(f"design {kind!r}: valid designs are {', '.join(DESIGNS)}")
    if result.robot is None:
        raise ParameterError("--design needs --robot: the scenario simulates the identified arm")
    q0 = result.parts["holdout"].q[0]
    plant = Robot.from_urdf(urdf)
    m = np.diag(plant.M(q0))
    friction = result.friction
    head = [f'title = "{kind} designed by stickslip identify for {result.robot.name}"',
            f'description = "Plant: the identified arm with friction {friction.name!r} (the '
            f'hold-out winner); bounds with a {margin:.0%} margin (docs/identification.md)"',
            "", "[robot]", f'urdf = "{Path(urdf).name}"', "", "[friction]",
            f'model = "{friction.name}"']
    head += [f"{k} = {_toml(v)}" for k, v in friction.values.items() if v is not None]
    if kind == "regulator":
        tau_max = regulator_bound(result, margin)
        params = design_regulator(q_max, tau_max, m * omega**2, 2.0 * m * omega,
                                  eps=np.maximum(0.5 * tau_max, 1e-3))
        body = ["", "[controller]", 'type = "cai_song_regulator"']
        body += [f"{k} = {_toml(v)}" for k, v in params.items()]
        body += ["", "[reference]", f"q = {_toml(q0 + step)}"]
    else:
        if nominal_urdf is None:
            raise ParameterError("design 'tracking' needs the nominal model's URDF")
        bounds = tracking_bounds(result, plant, margin)
        body = ["", "[controller]", 'type = "cai_song_tracking"',
                f'nominal_robot = "{Path(nominal_urdf).name}"', f"lam = {omega / 2:g}",
                f"kd = {_toml(2.0 * m * omega)}", "a = 10.0", "b = 1.0"]
        body += [f"{k} = {v:.6g}" for k, v in bounds.items()]
        body += ["", "[reference]", 'type = "sinusoid"', f"amplitude = {step:g}",
                 "frequency = 0.2", f"offset = {_toml(q0)}"]
    # the tracking loop is stiff (gain rho0 (a + b t) on light wrist joints): a fixed step
    # diverges, LSODA (the event method) is stiff-aware; the regulator runs on timestep
    method = ['method = "timestep"', f"dt = {dt:g}"] if kind == "regulator" else [
        'method = "event"']
    tail = ["", "[initial]", f"q = {_toml(q0)}", "", "[simulation]",
            f"duration = {duration:g}", *method]
    return "\n".join(head + body + tail) + "\n"


def _toml(value) -> str:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    return "[" + ", ".join(f"{x:.10g}" for x in arr) + "]"
