"""The ``karnopp`` method: the paper's own scheme, for faithful reproduction.

Fixed-step classical RK4 on the plant of Eq. (4) with the friction of Eqs. (1)-(3)
and (5): outside Karnopp's zero-velocity band ``|v_i| > DV`` (Eq. 2) a joint slides
with ``-sgn(v_i) tau_slip``; inside it, the joint's stiction cancels its own applied
torque up to ``tau_max`` (Eq. 3), joint by joint,

    tau_stick_i = tau_appl_i             if |tau_appl_i| < tau_max_i
                  tau_max_i sgn(tau_appl_i)  otherwise,     tau_fric_i = -tau_stick_i,

where ``tau_appl = tau - C(q, v) v - G(q)`` is every non-friction torque on the
joint. Inertial coupling from other joints is ignored, as in the paper, so a joint
"stuck" in the band can still drift.

The paper does not say when its simulation evaluated the controller. Two readings are
offered (``SimulationOptions.karnopp_control``):

- ``"stage"`` (default): the controller is evaluated at every RK4 stage, i.e. an
  analog controller inside the integrator;
- ``"hold"``: the torque computed at the start of each step is held over the step (a
  digital controller with a zero-order hold of period ``dt``), which the paper's remark
  that the torque jumps "will not happen if an analog controller is implemented"
  (Section 5.1) suggests. The plant, its friction rule and any controller state are
  still integrated by RK4.
"""

from __future__ import annotations

import numpy as np

from ..results.trajectory import EventKind
from .closed_loop import ClosedLoop
from .jit import python_version
from .options import SimulationOptions
from .recorder import Recorder
from .step_rules import FINE, diverged, divergence_error, saturate

_saturate = python_version(saturate)  # on (nv,) arrays


class KarnoppSimulator:
    """Fixed-step RK4 with Karnopp's zero-velocity band and the per-joint stiction rule:
    the numpy reference (:mod:`.plan` registers the method; the compiled loop,
    :mod:`.karnopp_run`, gives the same trajectory)."""

    def __init__(self, loop: ClosedLoop, options: SimulationOptions, recorder: Recorder) -> None:
        self.loop, self.opts, self.rec = loop, options, recorder
        self.stats = {"steps": 0, "rhs_evaluations": 0, "events": 0}
        nv = loop.nv
        self.slices = (slice(0, nv), slice(nv, 2 * nv), slice(2 * nv, 2 * nv + loop.nz),
                       slice(2 * nv + loop.nz, 2 * nv + loop.nz + loop.nc))

    def evaluate(self, t: float, x: np.ndarray, held: tuple | None = None):
        """State derivative, torque, friction, band mask and reference at ``(t, x)``.

        ``held``: the ``(tau, ref)`` of the step's first stage, reused instead of
        evaluating the controller (``karnopp_control = "hold"``).
        """
        loop = self.loop
        q, v, z, xc = (x[s] for s in self.slices)
        terms = loop.robot.terms(q, v)
        tau, ref = held if held is not None else loop.control(t, q, v, terms, xc)
        zdot = z
        band = np.abs(v) <= self.opts.zero_velocity_band
        if loop.stateful:
            f = loop.friction.torque(q, v, z)  # type: ignore[attr-defined]
            zdot = loop.friction.state_derivative(q, v, z)  # type: ignore[attr-defined]
        elif not loop.set_valued:
            f = loop.friction.slip_torque(q, v)
        else:
            bound = loop.friction.tau_max(q)
            stick = -_saturate(tau - terms.nle, bound)  # Eq. (3), saturated at tau_max
            f = np.where(band, stick, -np.sign(v) * loop.friction.tau_slip(q, v))  # Eq. (5)
        a = loop.robot.aba(q, v, tau + f)
        self.stats["rhs_evaluations"] += 1
        xdot = np.concatenate([v, a, zdot, loop.controller_rate(t, q, v, ref, xc)])
        return xdot, tau, f, band, ref

    def run(self, q0: np.ndarray, v0: np.ndarray) -> tuple[bool, str]:
        loop, opts, nv = self.loop, self.opts, self.loop.nv
        dt = opts.dt
        n_steps = opts.n_steps
        z0, xc0 = loop.initial_extra()
        x = np.concatenate([q0, v0, z0, xc0]).astype(float)
        stuck_prev = None
        for k in range(n_steps + 1):
            t = k * dt
            k1, tau, f, band, ref = self.evaluate(t, x)
            if loop.set_valued:  # Karnopp's band: "stuck" is |v| <= DV (Eq. 2)
                stuck = band
            elif loop.stateful:  # LuGre: pre-sliding below the same speed
                stuck = np.abs(x[nv:2 * nv]) <= opts.zero_velocity_band
            else:  # smooth friction (none, gaz_panda) holds nothing, as in the other methods
                stuck = np.zeros(nv, bool)
            if stuck_prev is not None:
                for i in np.flatnonzero(stuck != stuck_prev):
                    self.rec.event(t, i, EventKind.STICK if stuck[i] else EventKind.SLIP)
                    self.stats["events"] += 1
            stuck_prev = stuck
            if k % opts.record_every == 0 or k == n_steps:
                self.rec.sample(t, x[:nv], x[nv:2 * nv], tau, f, stuck, ref.q, ref.v)
            if k == n_steps:
                break
            held = (tau, ref) if opts.karnopp_control == "hold" else None
            k2 = self.evaluate(t + dt / 2, x + dt / 2 * k1, held)[0]
            k3 = self.evaluate(t + dt / 2, x + dt / 2 * k2, held)[0]
            k4 = self.evaluate(t + dt, x + dt * k3, held)[0]
            x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            check = diverged(x_next[nv:2 * nv], tau, f, opts.max_velocity)
            if check == FINE:  # the rest of the state too (q, LuGre's z, a controller's)
                check = diverged(x_next, tau, f, np.inf)
            if check != FINE:
                if k % opts.record_every:  # keep the last finite state
                    self.rec.sample(t, x[:nv], x[nv:2 * nv], tau, f, stuck, ref.q, ref.v)
                raise divergence_error(t + dt, check, opts.max_velocity)
            x = x_next
            self.stats["steps"] += 1
        return True, ""
