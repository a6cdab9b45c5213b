"""The ``timestep`` method: fixed step, velocity level, friction impulses in a box.

One step from ``(q_k, v_k)`` with the torque ``tau_k`` held over the step (the
controller is sampled at ``dt``, as on a digital controller):

1. Sliding joints get the slip friction ``-sgn(v) tau_slip`` and the free velocity is
   ``v_free = v + dt aba(q, v, tau + f_slip)``: one Pinocchio call.
2. If no joint is at rest and none would reach zero velocity (``v_free`` keeps the
   sign of ``v``), that is the new velocity.
3. Otherwise the joints at rest or crossing zero get a friction torque in their box
   ``|f_i| <= tau_max_i``, solved exactly (:func:`~.stiction.solve_box_lcp`) so that
   every joint the box can hold ends the step with ``v = 0`` exactly; those that
   break away slide on with their slip friction (their box shrinks to the slip level
   and the whole box is solved again). ``friction_solver = "pgs"`` or ``"admm"``
   solves each box with Pinocchio's iterative constraint solvers instead
   (:mod:`.pin_friction`).
4. ``q_{k+1} = q_k + dt v_{k+1}`` (semi-implicit Euler).

LuGre's bristle state is advanced implicitly with the velocity (its stiff damping
would make an explicit step unstable at usual ``dt``).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import DivergenceError
from .closed_loop import ClosedLoop
from .options import SimulationOptions
from .recorder import Recorder
from .stiction import solve_box_lcp


class TimestepSimulator:
    """Fixed-step velocity-level integration of a :class:`ClosedLoop`."""

    def __init__(self, loop: ClosedLoop, options: SimulationOptions, recorder: Recorder) -> None:
        self.loop, self.opts, self.rec = loop, options, recorder
        self.stats = {"steps": 0, "friction_solves": 0, "events": 0}
        self.box_solver = None
        if options.friction_solver != "exact":
            from .pin_friction import PinocchioBoxSolver

            self.box_solver = PinocchioBoxSolver(loop.robot.model, options.friction_solver,
                                                 options.dt, options.solver_tol,
                                                 options.solver_max_iter)

    def friction_step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                      terms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """New velocity, friction torque over the step, and which joints were held."""
        robot, fr, dt = self.loop.robot, self.loop.friction, self.opts.dt
        nv = self.loop.nv
        moving = v != 0.0
        slip = fr.tau_slip(q, v)
        f = np.where(moving, -np.sign(v) * slip, 0.0)
        v_free = v + dt * robot.aba(q, v, tau + f)
        box = ~moving | (v_free * np.sign(v) <= 0.0)
        if not box.any():
            return v_free, f, np.zeros(nv, bool)
        bound = fr.tau_max(q)
        if not moving.any():  # everything at rest: holding needs no inertia matrix
            hold = terms.nle - tau
            if np.all(np.abs(hold) <= bound):
                return np.zeros(nv), hold, np.ones(nv, bool)
        self.stats["friction_solves"] += 1
        Minv = robot.Minv(q)
        while True:
            v_next, f_step, held = self._box_solve(Minv, v_free, f, box, bound, slip)
            # Coupling through M^-1 can carry a sliding joint across zero: box it too.
            crossed = moving & ~box & (v_next * np.sign(v) <= 0.0)
            if not crossed.any():
                return v_next, f_step, held
            box |= crossed

    def _box_solve(self, Minv, v_free, f_slip, box, bound, slip):
        """Friction of the boxed joints: an exact box solve, bounds lowered on breakaway.

        The boxed joints first get the box ``|f_i| <= tau_max_i``. A joint that ends at
        its bound breaks away and slides, so its friction drops to the slip level at rest
        (``<= tau_max``): its box shrinks to that level and the whole box is solved again,
        until no further joint breaks away (at most once per joint). Every solve is a
        complete box problem, so the result keeps box, complementarity and dissipation
        (``f_i v_i <= 0``) for all boxed joints together, including the inertial coupling
        between a joint that breaks away and the ones still held.
        """
        dt, nv = self.opts.dt, self.loop.nv
        f = f_slip.copy()
        active = np.flatnonzero(box)
        c = v_free - dt * Minv[:, active] @ f[active]  # without the boxed joints' friction
        level = np.minimum(slip[active], bound[active])
        limit = bound[active].astype(float)
        W = dt * Minv[np.ix_(active, active)]
        while True:
            if self.box_solver is None:
                fa, _, held_a = solve_box_lcp(W, c[active], limit)
            else:
                fa, _, held_a = self.box_solver.solve(W / dt, c[active], limit, active)
            broke = ~held_a & (limit > level)
            if not broke.any():
                break
            limit[broke] = level[broke]
        f[active] = fa
        v_next = c + dt * Minv[:, active] @ fa
        held = np.zeros(nv, bool)
        held[active[held_a]] = True
        v_next[held] = 0.0
        return v_next, f, held

    def stateful_step(self, q, v, tau, z, terms):
        fr, dt = self.loop.friction, self.opts.dt
        A, D = fr.implicit_terms(q, v, z, dt)  # type: ignore[attr-defined]
        M = terms.M
        v_next = np.linalg.solve(M + dt * np.diag(D), M @ v + dt * (tau - terms.nle - A))
        return v_next, -(A + D * v_next), fr.next_state(q, v, v_next, z, dt)  # type: ignore[attr-defined]

    def run(self, q0: np.ndarray, v0: np.ndarray) -> tuple[bool, str]:
        """Step to the end; sample ``k`` holds the state at ``t_k`` and the torques of the
        step that led there (friction opposes the velocity it produced)."""
        loop, opts, rec = self.loop, self.opts, self.rec
        dt, nv = opts.dt, loop.nv
        n_steps = opts.n_steps
        every = opts.record_every
        q, v = q0.astype(float).copy(), v0.astype(float).copy()
        z, xc = loop.initial_extra()
        held_prev = None
        last_step = None  # torques of the step that led to the current state
        recorded = 0  # index of the last recorded step
        for k in range(n_steps):
            t = k * dt
            terms = loop.robot.terms(q, v)
            tau, ref = loop.control(t, q, v, terms, xc)
            if loop.stateful:
                v_next, f, z_next = self.stateful_step(q, v, tau, z, terms)
                held = np.abs(v_next) < opts.zero_velocity_band
            elif loop.set_valued:
                v_next, f, held = self.friction_step(q, v, tau, terms)
                z_next = z
            else:
                f = loop.friction.slip_torque(q, v)
                v_next, held, z_next = v + dt * loop.robot.aba(q, v, tau + f), np.zeros(nv, bool), z
            if held_prev is None:
                rec.sample(t, q, v, tau, f, held & (v == 0), ref.q, ref.v)
            else:
                self._transitions(t, held_prev, held, v, v_next)
            held_prev = held
            q_next = q + dt * v_next
            if not (np.all(np.isfinite(v_next)) and np.max(np.abs(v_next)) <= opts.max_velocity
                    and np.all(np.isfinite(q_next))):
                if last_step is not None and recorded < k:  # keep the last finite state
                    rec.sample(t, q, v, *last_step, ref.q, ref.v)
                raise DivergenceError.too_fast(t + dt, float(np.max(np.abs(v_next))),
                                               opts.max_velocity)
            xc = xc + dt * loop.controller_rate(t, q, v, ref, xc)
            q = q_next
            v, z = v_next, z_next
            self.stats["steps"] += 1
            last_step = (tau, f, held)
            if (k + 1) % every == 0 or k + 1 == n_steps:
                recorded = k + 1
                ref_next = loop.reference.sample(t + dt)
                rec.sample(t + dt, q, v, tau, f, held, ref_next.q, ref_next.v)
        return True, ""

    def _transitions(self, t, held_prev, held, v, v_next) -> None:
        """A joint held over [t, t + dt] is at rest from t + dt; one released starts at t."""
        for i in np.flatnonzero(held != held_prev):
            if held[i]:
                self.rec.event(t + (self.opts.dt if v[i] != 0.0 else 0.0), i, "stick")
            else:
                self.rec.event(t, i, "slip")
            self.stats["events"] += 1
        for i in np.flatnonzero((v * v_next < 0) & ~held):
            self.rec.event(t, i, "reverse")
