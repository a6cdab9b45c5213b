"""From an identification to a runnable scenario: the Cai-Song regulator designed for it.

The plant of the scenario is the identified arm (its URDF as written by the run) with
the friction model that won on the hold-out part. The regulator's ``tau_max`` is the
breakaway estimate plus two standard uncertainties, times ``1 + margin`` (and never
below the fitted model's own breakaway bound), and ``eps, alpha`` come from
:func:`~stickslip.controllers.regulator.design_regulator` for the requested ``q_max``
(Eq. 8). ``stickslip run`` then reports under ``regulator.within_q_max`` whether the
tolerance was met in simulation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..controllers.regulator import design_regulator
from ..exceptions import ParameterError
from .pipeline import IdentificationResult

DESIGNS = ("regulator",)


def regulator_bound(result: IdentificationResult, margin: float) -> np.ndarray:
    """``tau_max`` the regulator assumes [N·m], per joint (see the module docstring)."""
    est = np.array([result.breakaway[j].tau_max + 2.0 * result.breakaway[j].std
                    for j in result.joint_names])
    q = result.parts["holdout"].q[0]
    model_bound = np.asarray(result.friction.tau_max(q), dtype=float)
    return (1.0 + margin) * np.maximum(est, model_bound)


def design_scenario(result: IdentificationResult, urdf: str | Path, *, kind: str = "regulator",
                    q_max: float = 1e-2, omega: float = 10.0,
                    margin: float = 0.2, step: float = 0.1, duration: float = 3.0,
                    control_dt: float | None = None, dt: float = 1e-3) -> str:
    """The TOML text of a scenario that runs the designed controller on the identified arm.

    Args:
        result: an identification with a robot.
        urdf: the arm's URDF (written by the identification run), relative to the scenario.
        kind: ``"regulator"`` (the tracking design is not implemented in this version).
        q_max: requested bound on each joint's final error [rad] (Eq. 8).
        omega: PD bandwidth [rad/s]: ``kp = M_jj omega^2``, ``kv = 2 M_jj omega`` with
            ``M(q0)`` of the identified arm (critically damped joints, decoupled).
        margin: relative margin on the breakaway estimate.
        step: the set-point is this far [rad] from the start on every joint.
        duration: simulated time [s].
        control_dt: period of a sampled controller [s]; None for an analog one.
        dt: step of the ``timestep`` method [s] (its velocity-level stick/slip solve holds a
            stuck joint exactly, so it needs no event location; the event method is much
            slower on a 7-joint arm whose joints stick one after another).
    """
    if kind not in DESIGNS:
        raise ParameterError(f"--design {kind!r}: valid designs are {', '.join(DESIGNS)} (the "
                             "tracking design, Table V's beta bounds, is not implemented)")
    if result.robot is None:
        raise ParameterError("--design needs --robot: the scenario simulates the identified arm")
    tau_max = regulator_bound(result, margin)
    eps = np.maximum(0.5 * tau_max, 1e-3)
    q0 = result.parts["holdout"].q[0]
    m = np.diag(result.robot.M(q0))
    params = design_regulator(q_max, tau_max, m * omega**2, 2.0 * m * omega, eps=eps,
                              dt=control_dt)
    friction = result.friction
    lines = [
        f'title = "Cai & Song regulator designed by stickslip identify for {result.robot.name}"',
        'description = """',
        f"Plant: the identified arm with friction '{friction.name}' (the hold-out winner).",
        f"Regulator tau_max = (1 + {margin:g}) x max(breakaway estimate + 2 std, model bound);",
        f"eps = tau_max / 2, alpha from Eq. (8) for q_max = {q_max:g} rad.",
        '"""', "", "[robot]", f'urdf = "{Path(urdf).as_posix()}"', "", "[friction]",
        f'model = "{friction.name}"',
    ]
    for key, value in friction.values.items():
        if value is not None:
            lines.append(f"{key} = {_toml(value)}")
    lines += ["", "[controller]", 'type = "cai_song_regulator"']
    lines += [f"{k} = {_toml(v)}" for k, v in params.items()]
    lines += ["", "[reference]", f"q = {_toml(q0 + step)}", "", "[initial]", f"q = {_toml(q0)}",
              "", "[simulation]", f"duration = {duration:g}", 'method = "timestep"',
              f"dt = {dt:g}"]
    if control_dt is not None:
        lines.append(f"control_dt = {control_dt:g}")
    return "\n".join(lines) + "\n"


def _toml(value) -> str:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    return "[" + ", ".join(f"{x:.10g}" for x in arr) + "]"
