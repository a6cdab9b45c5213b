"""Breakaway torques measured in simulation, as on a test bench (Appendix A of the paper).

At a static configuration ``q`` with every other joint locked by a brake, joint ``i``
stays at rest exactly while its applied torque ``u`` satisfies

    G_i(q) - tau_max_i(q)  <=  u  <=  G_i(q) + tau_max_i(q),

so the largest torque that keeps it static (the paper's ``tau_ma,i``) is the upper
end of that interval and the smallest the lower end. :func:`measure_breakaway` finds
both ends by probing: each probe simulates the plant (the project's simulator, the
``event`` or ``timestep`` method) from rest under a constant torque for a short time
and reports whether the joint stayed stuck or which way it moved; a bracketing search
and bisection narrow each end to ``resolution``. Nothing about ``G`` or the friction
is read from the model: the simulator's stick/slip resolution answers each probe.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..controllers.controller import Controller
from ..exceptions import ParameterError, SimulationError
from ..friction.friction import Friction, StatefulFriction
from ..reference import RefSample, SetPoint
from ..robot import Robot, Terms
from ..simulation import ClosedLoop, SimulationOptions, simulate

BRAKE = 1e6  # breakaway torque of a locked joint [N·m]; see BrakedFriction
PROBE_METHODS = ("event", "timestep")
# How finely a probe itself decides stick/slip [N·m]: the timestep box solve's force
# tolerance, 1e-12 of the largest bound (the brake's), and event's 1e-10 relative one.
PROBE_FLOOR = 1e-12 * (1.0 + BRAKE)
_MAX_DOUBLINGS = 60
_MAX_BISECTIONS = 200  # halvings of a bracket: far past float64's 53 bits of any bracket


@dataclass(frozen=True)
class Breakaway:
    """The static interval of one joint at one configuration.

    Attributes:
        lower: smallest torque that keeps the joint static [N·m] (``G - tau_max``).
        upper: largest torque that keeps it static [N·m] (``G + tau_max``, Eq. A4's
            ``tau_ma``).
        resolution: the width each end was bisected to [N·m]; each end is within
            ``resolution / 2 + PROBE_FLOOR`` of the truth.
        probes: number of simulations run.
    """

    lower: float
    upper: float
    resolution: float
    probes: int

    @property
    def center(self) -> float:
        """The torque that balances the static load, ``G_i(q)`` [N·m]."""
        return 0.5 * (self.lower + self.upper)

    @property
    def half_width(self) -> float:
        """The breakaway torque, ``tau_max_i(q)`` [N·m]."""
        return 0.5 * (self.upper - self.lower)


class BrakedFriction(Friction):
    """The plant's friction with every joint except ``free`` locked by a brake.

    A locked joint keeps the plant's slip friction but has a breakaway of ``BRAKE``
    (1e6 N·m): far above any load of the arms shipped or loaded by name, and small
    enough that the ``timestep`` method's box solve, whose force tolerance is 1e-12 of
    the largest bound, still decides the free joint's stick/slip to 1e-6 N·m.
    """

    name = "braked"

    def __init__(self, base: Friction, free: np.ndarray) -> None:
        super().__init__()
        self.base, self.free = base, np.asarray(free, dtype=bool)

    def tau_slip(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.base.tau_slip(q, v)

    def tau_max(self, q: np.ndarray) -> np.ndarray:
        return np.where(self.free, self.base.tau_max(q), BRAKE)


class AppliedTorque(Controller):
    """Open loop: ``tau = u``, a constant torque vector set by the experimenter."""

    name = "applied_torque"

    def __init__(self, nv: int) -> None:
        super().__init__()
        self.u = np.zeros(nv)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: RefSample, terms: Terms,
                state: np.ndarray | None = None) -> np.ndarray:
        return self.u.copy()


class _Bench:
    """One joint at one configuration, others braked: ``probe(u)`` -> -1, 0 or +1."""

    def __init__(self, robot: Robot, friction: Friction, q: np.ndarray, joint: int,
                 method: str, probe_time: float) -> None:
        free = np.zeros(robot.nv, bool)
        free[joint] = True
        self.controller = AppliedTorque(robot.nv)
        self.loop = ClosedLoop(robot, BrakedFriction(friction, free), self.controller,
                               SetPoint(robot.nv, robot.joint_names, q=q))
        self.options = SimulationOptions(duration=probe_time, method=method, dt=probe_time,
                                         output_dt=probe_time)
        self.q, self.joint, self.probes = np.array(q, dtype=float), joint, 0

    def probe(self, u: float) -> int:
        """0 if the joint stays at rest under torque ``u``, else the sign of its motion."""
        self.controller.u[self.joint] = u
        self.probes += 1
        traj = simulate(self.loop, self.q, np.zeros_like(self.q), self.options)
        if not traj.success:
            raise SimulationError(f"breakaway probe at u = {u:g} N·m failed: {traj.message}")
        if traj.stuck[:, self.joint].all():
            return 0
        moved = traj.q[-1, self.joint] - self.q[self.joint]
        return int(np.sign(moved if moved != 0.0 else traj.v[-1, self.joint]))


def measure_breakaway(robot: Robot, friction: Friction, q: np.ndarray, joint: int, *,
                      resolution: float = 1e-4, method: str = "timestep",
                      probe_time: float = 1e-3, step: float = 1.0) -> Breakaway:
    """Both ends of joint ``joint``'s static torque interval at ``q``, by simulation.

    Args:
        robot: the plant.
        friction: the plant's friction, bound to ``robot`` (set-valued or none; not LuGre).
        q: the static configuration, shape (nv,).
        joint: index of the joint measured (velocity order); the others are braked.
        resolution: width [N·m] to which each end is bisected.
        method: ``"event"`` or ``"timestep"``: the simulator that answers each probe.
        probe_time: simulated time of each probe [s].
        step: first torque step of the bracketing search [N·m].
    """
    if method not in PROBE_METHODS:
        raise ParameterError(f"breakaway: 'method' must be one of {', '.join(PROBE_METHODS)}, "
                             f"got {method!r}")
    if isinstance(friction, StatefulFriction):
        raise ParameterError(f"breakaway: friction '{friction.name}' has no set-valued "
                             "stiction to break away from; measure on a static friction model")
    if not (resolution > 0 and probe_time > 0 and step > 0):
        raise ParameterError("breakaway: 'resolution', 'probe_time' and 'step' must be > 0")
    if resolution < PROBE_FLOOR:
        raise ParameterError(f"breakaway: 'resolution' = {resolution:g} N·m is below the "
                             f"probes' own floor {PROBE_FLOOR:.3g} N·m (a finer bisection "
                             "cannot sharpen the answer); use a resolution >= that")
    bench = _Bench(robot, friction, q, joint, method, probe_time)
    seen: dict[float, int] = {}

    def s(u: float) -> int:
        if u not in seen:
            seen[u] = bench.probe(u)
        return seen[u]

    for direction in (+1, -1):  # bracket: a torque that pushes each way
        u = direction * step
        for _ in range(_MAX_DOUBLINGS):
            if s(u) == direction:
                break
            u *= 2.0
        else:
            raise SimulationError(f"breakaway: joint {joint} did not move under "
                                  f"|u| = {abs(u):g} N·m")
    lower = _bisect(s, seen, -1, resolution)
    upper = _bisect(s, seen, +1, resolution)
    return Breakaway(lower, upper, resolution, bench.probes)


def _bisect(s, seen: dict[float, int], side: int, resolution: float) -> float:
    """Midpoint of the final bracket of the end where the probe turns to ``side``."""
    inside = [u for u, r in seen.items() if r != side]
    outside = [u for u, r in seen.items() if r == side]
    if side > 0:
        lo, hi = max(u for u in inside if u < min(outside)), min(outside)
    else:
        lo, hi = max(outside), min(u for u in inside if u > max(outside))
    for _ in range(_MAX_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if hi - lo <= resolution or not lo < mid < hi:  # done, or adjacent floats
            break
        if (s(mid) == side) == (side > 0):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)
