"""The benchmark's experiments: robots of growing n under PD + gravity with dry friction.

Every robot gets the same closed loop (the issue's reference work): ``pd_gravity``
with ``kp = 50``, ``kv = 5`` to a zero set-point, ``coulomb_viscous`` friction with
``a = 1``, ``b = 0.5``, ``tau_max = 1.5`` on every joint, starting at rest from
``q0_i = 0.3 sin(1.3 (i + 1))``, ``dt = 1e-3``. The Panda's gripper is locked (its
second finger mimics the first, and Pinocchio's ``aba``, the reference the costs are
measured against, refuses mimic joints): the arm's 7 joints.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..controllers import make_controller
from ..friction import make_friction
from ..reference import SetPoint
from ..robot import Robot
from ..robot.chain import load_chain
from ..simulation import ClosedLoop

FRICTION = {"a": 1.0, "b": 0.5, "tau_max": 1.5}
GAINS = {"kp": 50.0, "kv": 5.0}
DT = 1e-3

ROBOTS_FULL = ("cai_song_2link", "ur5", "panda", "chain2", "chain4", "chain8", "chain16",
               "chain32")
ROBOTS_QUICK = ("cai_song_2link", "ur5", "chain16")
#: what ``bench --quick`` leaves to the full bench (none of it is a bar): the same
#: measures on more robots, and longer or repeated ones
QUICK_LEAVES_OUT = (
    "the Panda, chain2, chain4, chain8 and chain32 (quick: the 2-link arm, UR5, chain16)",
    "every run on two threads (run_batch, abaInParallel, mujoco.rollout): wall time, "
    "meaningless on a loaded machine",
    "7 repeats (quick: 3, 2 for batch and rollout runs)",
    "the oscillator at dt = 1e-4 (timestep, karnopp, MuJoCo) and the event method at "
    "rtol = 1e-6 (quick: rtol = 1e-9)",
    "the first runs with an empty numba cache (cold_start)",
)
#: joints locked on load, by robot
LOCK = {"panda": ["panda_finger_joint1"]}


def load_robot(name: str, folder: Path) -> Robot:
    """A robot by name; ``chainN`` is the generated N-joint chain."""
    if name.startswith("chain") and name[5:].isdigit():
        return load_chain(int(name[5:]), folder)
    return Robot.load(name, lock=LOCK.get(name))


def pd_loop(robot: Robot, controller: str = "pd_gravity") -> ClosedLoop:
    fr = make_friction("coulomb_viscous", robot, **FRICTION)
    ctrl = make_controller(controller, **GAINS)
    ctrl.bind(robot)
    return ClosedLoop(robot, fr, ctrl, SetPoint(robot.nv, robot.joint_names))


def initial_state(nv: int) -> tuple[np.ndarray, np.ndarray]:
    return 0.3 * np.sin(1.3 * (np.arange(nv) + 1.0)), np.zeros(nv)


def batch_states(nv: int, B: int, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """B initial states around :func:`initial_state`, moving (Monte Carlo style)."""
    rng = np.random.default_rng(seed)
    q0, _ = initial_state(nv)
    return q0 + rng.uniform(-0.3, 0.3, (B, nv)), rng.uniform(-1.0, 1.0, (B, nv))
