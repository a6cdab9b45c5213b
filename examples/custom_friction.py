"""A friction model and a controller of your own, on the compiled timestep paths.

    python examples/custom_friction.py

Each class states its law once, per joint, with its parameters by name (see
docs/extending.md). Nothing in the package is edited: the compiled single-robot loop
and the compiled batch run both take the two laws, and their numbers match the numpy
loop's. ``register=True`` also gives the model a scenario name
(``[friction] model = "tanh_coulomb"``).
"""

from __future__ import annotations

import numpy as np

from stickslip import ClosedLoop, Robot, SetPoint, SimulationOptions, simulate
from stickslip.controllers import Controller
from stickslip.friction import Friction
from stickslip.params import Param
from stickslip.simulation.batch import simulate_batch


class RisingCoulomb(Friction, register=True):
    """Coulomb friction that rises towards ``a + c`` with speed, plus viscous friction:

        tau_slip = a + c tanh(|v| / v_c) + b |v|,   breakaway tau_max.
    """

    name = "rising_coulomb"
    params = (
        Param("a", doc="Coulomb level at low speed [N·m]"),
        Param("c", doc="rise of the Coulomb level with speed [N·m]"),
        Param("v_c", minimum=0.0, strict=True, doc="speed of the rise [rad/s], > 0"),
        Param("b", doc="viscous coefficient [N·m·s/rad]"),
        Param("tau_max", doc="breakaway torque [N·m]"),
    )

    @staticmethod
    def law(q, v, a, c, v_c, b, tau_max):
        speed = np.abs(v)
        return a + c * np.tanh(speed / v_c) + b * speed, tau_max


class SoftPD(Controller):
    """PD with a saturating stiction push, ``-kp e - kv (v - v_d) - f tanh(e / w)``."""

    name = "soft_pd"
    params = (Param("kp"), Param("kv"), Param("f"), Param("w", minimum=0.0, strict=True))
    stiffness, damping = "kp", "kv"  # what the step-size guard reads
    batches = True

    @staticmethod
    def law(q, v, q_ref, v_ref, kp, kv, f, w):
        e = q - q_ref
        return -kp * e - kv * (v - v_ref) - f * np.tanh(e / w)


def closed_loop(robot: Robot) -> ClosedLoop:
    friction = RisingCoulomb(a=0.8, c=0.4, v_c=0.05, b=0.3, tau_max=1.5)
    friction.bind(robot.nv, robot.joint_names)
    controller = SoftPD(kp=60.0, kv=6.0, f=2.0, w=1e-3)
    controller.bind(robot)
    return ClosedLoop(robot, friction, controller,
                      SetPoint(robot.nv, robot.joint_names, q=0.0))


def main() -> None:
    robot = Robot.load("ur5")
    loop = closed_loop(robot)
    q0, v0 = np.array([0.3, -0.5, 0.4, 0.2, -0.3, 0.1]), np.zeros(robot.nv)
    options = SimulationOptions(duration=1.0, method="timestep", dt=1e-3)
    fast = simulate(loop, q0, v0, options)
    general = simulate(loop, q0, v0, options.with_(loop="general"))
    print(f"single run: loop = {fast.stats['loop']!r}, max |q_fast - q_numpy| = "
          f"{np.max(np.abs(fast.q - general.q)):.2e} rad")
    batch = simulate_batch(loop, np.tile(q0, (4, 1)), np.zeros((4, robot.nv)),
                           options.with_(loop="fast"))
    print(f"batch of 4: compiled = {batch.stats['compiled']}, max |q_batch - q_single| = "
          f"{np.max(np.abs(batch.q[0] - fast.q)):.2e} rad")


if __name__ == "__main__":
    main()
