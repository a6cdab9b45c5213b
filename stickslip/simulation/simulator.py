"""``simulate``: one entry point over the three stick/slip methods."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from ..exceptions import ParameterError, SimulationError
from ..params import joint_vector
from ..trajectory import Trajectory
from .closed_loop import ClosedLoop
from .event import EventSimulator
from .fast_timestep import FastTimestepSimulator, unsupported_reason
from .karnopp import KarnoppSimulator
from .options import SimulationOptions
from .recorder import Recorder
from .timestep import TimestepSimulator

SIMULATORS = {"event": EventSimulator, "timestep": TimestepSimulator, "karnopp": KarnoppSimulator}


def simulate(loop: ClosedLoop, q0: Sequence[float] | np.ndarray, v0: Sequence[float] | np.ndarray,
             options: SimulationOptions | None = None, observers: Sequence = ()) -> Trajectory:
    """Simulate the closed loop from ``(q0, v0)``.

    Args:
        loop: robot, friction, controller and reference.
        q0, v0: initial joint positions and velocities, shape (nv,).
        options: method, duration, step sizes (defaults: ``event``, 1 s).
        observers: objects notified of each recorded sample (e.g. a viewer).

    Returns:
        The trajectory. A run that diverges stops there: ``success`` is False, the
        ``message`` says when, and the samples computed so far are kept.
    """
    opts = options or SimulationOptions()
    robot = loop.robot
    q0 = joint_vector("initial", "q", q0, robot.nv, robot.joint_names)
    v0 = joint_vector("initial", "v", v0, robot.nv, robot.joint_names)
    recorder = Recorder(robot.joint_names, tuple(observers))
    sim = _simulator(loop, opts, recorder, tuple(observers))
    recorder.start(robot, opts)
    start = time.perf_counter()
    try:
        success, message = sim.run(q0, v0)
    except SimulationError as exc:
        success, message = False, str(exc)
    stats = dict(sim.stats, wall_time_s=time.perf_counter() - start)
    if opts.method == "timestep" or opts.control_dt is not None:
        control = "sampled"
    else:
        control = "continuous"
    if not success and recorder.n_samples == 0:
        raise SimulationError(message)
    return recorder.finish(opts.method, control, success, message, stats)


def _simulator(loop: ClosedLoop, opts: SimulationOptions, recorder: Recorder, observers: tuple):
    """The method's simulator; for ``timestep`` the compiled loop where it applies."""
    if opts.method != "timestep":
        return SIMULATORS[opts.method](loop, opts, recorder)
    reason = None if opts.loop == "general" else unsupported_reason(loop, opts, observers)
    if opts.loop == "fast" and reason is not None:
        raise ParameterError(f"simulation: loop = 'fast' is not available: {reason}; "
                             "use loop = 'auto' or 'general'")
    if opts.loop != "general" and reason is None:
        return FastTimestepSimulator(loop, opts, recorder)
    sim = TimestepSimulator(loop, opts, recorder)
    sim.stats["loop"] = "general"
    if opts.loop == "auto":
        sim.stats["loop_note"] = f"general loop: {reason}"
    return sim
