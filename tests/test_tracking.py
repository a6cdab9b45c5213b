"""The sliding-variable controllers: Eq. (35) and its switching baselines.

Pinocchio is the oracle for the feedforward of Eq. (36); Theorem 2's Lyapunov function
(Eq. 39) is checked along exact-model runs; Case 2 of the paper (wrong masses, unknown
position-dependent friction) checks smoothness and convergence of r against
``sliding_mode``'s chattering.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from conftest import load_robot

import stickslip.paper
from stickslip import (
    ClosedLoop,
    Scenario,
    SimulationOptions,
    make_controller,
    make_friction,
    metrics,
    simulate,
)
from stickslip.controllers import CONTROLLERS, CaiSongTracking, CaiSongTrackingPractical
from stickslip.reference import RefSample, Sinusoid

CASE2 = Path(stickslip.paper.__file__).resolve().parent / "case2.toml"  # as shipped
GAINS = dict(lam=100.0, kd=[30.0, 20.0], beta1=2.0, beta2=2.0, beta3=20.0, xi0=1.3, xi_v=1.1)


def bound(kind, robot, model=None, **params):
    controller = make_controller(kind, **params)
    controller.bind(robot, model=model)
    return controller


def test_controllers_are_registered():
    for name in ("cai_song_tracking", "cai_song_tracking_practical", "sliding_mode",
                 "boundary_layer"):
        assert CONTROLLERS[name].name == name


@pytest.mark.parametrize("name", ["cai_song_2link", "ur5", "panda"])
def test_feedforward_is_the_nominal_inverse_dynamics_on_the_surface(name, rng):
    """With r = 0 (qdot = v_r), Eq. (36) is RNEA(q, qdot, a_r) of the *nominal* robot."""
    robot = load_robot(name)
    nominal = robot.with_joint_masses(1.5 * robot.joint_masses)
    c = bound("cai_song_tracking", robot, nominal, **{**GAINS, "kd": 10.0}, a=100.0, b=10.0)
    nv = robot.nv
    q_d, v_d, a_d = (rng.uniform(-1, 1, nv) for _ in range(3))
    e = rng.uniform(-0.1, 0.1, nv)
    q = q_d + e
    v = v_d - 100.0 * e  # on the sliding surface: r = edot + lam e = 0
    ref = RefSample(q_d, v_d, a_d)
    s = c.sliding(q, v, ref)
    np.testing.assert_allclose(s.r, 0.0, atol=1e-12)
    ff = c.feedforward(robot.terms(q, v), s)
    np.testing.assert_allclose(ff, nominal.rnea(q, v, s.a_r), rtol=1e-10, atol=1e-10)
    assert not np.allclose(ff, robot.rnea(q, v, s.a_r))  # the plant differs


def test_rho0_is_eq_b1():
    robot = load_robot("cai_song_2link")
    c = bound("cai_song_tracking", robot, **GAINS, xi_q=0.5, a=100.0, b=10.0)
    q, v = np.array([0.3, -0.4]), np.array([1.0, 2.0])
    ref = RefSample(np.array([0.2, -0.3]), np.array([0.5, 1.5]), np.array([1.0, -1.0]))
    s = c.sliding(q, v, ref)
    np.testing.assert_allclose(s.v_r, ref.v - 100.0 * (q - ref.q))
    np.testing.assert_allclose(s.a_r, ref.a - 100.0 * (v - ref.v))
    np.testing.assert_allclose(s.r, v - s.v_r)
    speed = np.hypot(1.0, 2.0)
    expected = (2.0 * np.linalg.norm(s.a_r) + 2.0 * speed * np.linalg.norm(s.v_r) + 20.0
                + 1.3 + 1.1 * speed + 0.5 * np.hypot(0.3, 0.4))
    assert c.rho0(q, v, s) == pytest.approx(expected, rel=1e-14)


def test_robust_terms_tanh_sign_and_saturation():
    robot = load_robot("cai_song_2link")
    r = np.array([-0.02, -1e-4, 0.0, 3e-3])
    tracking = bound("cai_song_tracking", robot, **GAINS, a=100.0, b=10.0)
    np.testing.assert_allclose(tracking.switching(2.0, r), np.tanh(120.0 * r))
    practical = bound("cai_song_tracking_practical", robot, **GAINS, a=100.0)
    np.testing.assert_allclose(practical.switching(50.0, r), np.tanh(100.0 * r))
    smc = bound("sliding_mode", robot, **GAINS)
    np.testing.assert_array_equal(smc.switching(0.0, r), [-1.0, -1.0, 0.0, 1.0])
    layer = bound("boundary_layer", robot, **GAINS, phi=0.01)
    np.testing.assert_allclose(layer.switching(0.0, r), [-1.0, -0.01, 0.0, 0.3])
    # phi = 1/a: the boundary layer is tanh's linear approximation at r = 0 (Remark 2)
    small = np.array([1e-7])
    assert layer.switching(0.0, small) == pytest.approx(practical.switching(0.0, small))


def test_gamma0_is_eq_42():
    c = CaiSongTracking(**GAINS, a=100.0, b=10.0)
    alpha0 = 0.6
    assert c.gamma0(3.0, alpha0) == pytest.approx(np.log(1.6 / 0.4) / (2 * 130.0))
    assert c.gamma0(30.0, alpha0) < c.gamma0(3.0, alpha0)
    assert CaiSongTrackingPractical(**GAINS, a=100.0).gamma0(30.0, alpha0) == \
        pytest.approx(np.arctanh(0.6) / 100.0)


@pytest.mark.parametrize("name", ["cai_song_2link", "ur5"])
def test_theorem_2_lyapunov_function_decays_with_exact_model(name):
    """No uncertainty (exact model, no friction, rho0 = 0): M rdot + C r + kd r = 0, so
    V0 = r^T M r / 2 (Eq. 39) never rises and decays at least like exp(-2 eta t)."""
    robot = load_robot(name)
    nv = robot.nv
    c = bound("cai_song_tracking", robot, lam=20.0, kd=5.0, beta1=0.0, beta2=0.0, beta3=0.0,
              a=100.0, b=10.0)
    ref = Sinusoid(nv, robot.joint_names, amplitude=0.5, frequency=0.3)
    loop = ClosedLoop(robot, make_friction("none", robot), c, ref)
    traj = simulate(loop, ref.sample(0.0).q + 0.05, np.zeros(nv),
                    SimulationOptions(duration=1.0, integrator="BDF"))
    r = c.sliding_variable(traj)
    V0 = 0.5 * np.einsum("ni,nij,nj->n", r, np.array([robot.M(q) for q in traj.q]), r)
    assert metrics.largest_rise(V0) <= 1e-9 * V0[0]
    eta = 5.0 / max(np.linalg.eigvalsh(robot.M(q)).max() for q in traj.q)
    assert V0[-1] <= np.exp(-2 * eta * 1.0) * V0[0]


# ------------------------------------------------------------- Case 2
@pytest.fixture(scope="module")
def case2():
    return Scenario.from_toml(CASE2)


@pytest.fixture(scope="module")
def case2_runs(case2):
    """Cai-Song (b = 10) and Remark 3's b = 0, analog control, BDF, 4 s (through the
    stiction at zero velocity would need 5 s; the sticks at the start are covered)."""
    out = {}
    for b in (10.0, 0.0):
        scenario = case2.with_values({"controller.b": b, "simulation.duration": 4.0})
        traj = scenario.run()
        out[b] = (traj, scenario.controller)
    return out


def test_case2_tracks_with_wrong_masses_and_unknown_friction(case2_runs):
    traj, controller = case2_runs[10.0]
    assert traj.success
    assert np.all(metrics.rms_error(traj) < 2e-4)  # rad, with 50 % mass errors
    assert np.all(np.abs(metrics.final_error(traj)) < 1e-4)
    r = np.abs(controller.sliding_variable(traj))
    early, late = r[(traj.t > 0.2) & (traj.t < 1.0)].max(axis=0), r[traj.t > 3.0].max(axis=0)
    assert np.all(late < early)  # r is driven toward zero ...
    assert np.all(late < 1e-2)
    assert np.all(metrics.chattering_count(traj) <= 10)  # ... with a smooth torque


def test_case2_time_varying_gain_beats_remark_3(case2_runs):
    """Theorem 2 vs Remark 3: with b t the ball r converges to keeps shrinking."""
    (traj_b, c_b), (traj_0, c_0) = case2_runs[10.0], case2_runs[0.0]
    late = traj_b.t > 3.0
    r_b = np.abs(c_b.sliding_variable(traj_b)[late]).max(axis=0)
    r_0 = np.abs(c_0.sliding_variable(traj_0)[late]).max(axis=0)
    assert np.all(r_b < 0.9 * r_0)


def test_case2_practical_class_equals_b_zero(case2):
    scenario = case2.with_values({"controller.b": 0.0})
    practical = CaiSongTrackingPractical(**{k: v for k, v in scenario.controller.values.items()
                                            if k != "b"})
    practical.bind(scenario.robot, model=scenario.controller.model)
    q, v = np.array([0.2, -0.1]), np.array([0.3, 0.1])
    ref = scenario.reference.sample(1.0)
    terms = scenario.robot.terms(q, v)
    np.testing.assert_allclose(practical.compute(7.0, q, v, ref, terms),
                               scenario.controller.compute(7.0, q, v, ref, terms), rtol=1e-14)


def test_case2_sliding_mode_chatters_and_cai_song_does_not(case2):
    """Both sampled at 100 kHz (sign switching cannot be integrated as an analog
    controller), recorded at 1 ms: the chattering count shows the difference."""
    counts, tv = {}, {}
    for kind in ("cai_song_tracking", "sliding_mode"):
        data = copy.deepcopy(case2.data)
        data["controller"]["type"] = kind
        if kind == "sliding_mode":
            del data["controller"]["a"], data["controller"]["b"]
        data["simulation"].update(method="timestep", dt=1e-5, output_dt=1e-3, duration=0.1)
        traj = Scenario.from_dict(data, base_dir=CASE2.parent).run()
        assert traj.success
        counts[kind] = metrics.chattering_count(traj)
        tv[kind] = metrics.torque_total_variation(traj)
    assert np.all(counts["cai_song_tracking"] <= 3)
    assert np.all(counts["sliding_mode"] >= 30)  # of 100 samples
    assert np.all(tv["sliding_mode"] > 5 * tv["cai_song_tracking"])
