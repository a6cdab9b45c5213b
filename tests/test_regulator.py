"""The Cai-Song regulator: Eq. (8)-(9) analysis, design helpers, Theorem 1 on many arms."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import load_robot

from stickslip import (
    ClosedLoop,
    SetPoint,
    SimulationOptions,
    make_controller,
    make_friction,
    metrics,
    simulate,
)
from stickslip.controllers.regulator import (
    CaiSongRegulator,
    alpha_for,
    design_regulator,
    eps_for,
    q_max,
    sampled_alpha_limit,
)
from stickslip.exceptions import ParameterError, SamplingWarning

# Case 1 of the paper: Table II friction (Eq. 46), Table III gains, start (1.0, 0.65).
TABLE_II = dict(tau_max=[1.0, 0.75], tau_a=[0.5, 0.325], qdot0=10.0, k_v=5.0)
TABLE_III = dict(kp=[41.9, 40.1], kv=30.0, eps=[0.04, 0.02], alpha=1e8, tau_max=[1.0, 0.75])
CASE1_Q0 = [1.0, 0.65]


def regulator_loop(robot, friction, **params):
    controller = make_controller("cai_song_regulator", **params)
    controller.bind(robot)
    return ClosedLoop(robot, friction, controller, SetPoint(robot.nv, robot.joint_names)), \
        controller


# ---------------------------------------------------------------- Eq. (8)
def test_q_max_equals_eq_21():
    tau_max, eps, alpha = np.array([1.0, 0.75]), np.array([0.04, 0.02]), 1e8
    tau_ms = tau_max + eps
    eq21 = np.log((tau_ms + tau_max) / (tau_ms - tau_max)) / (2 * alpha)
    np.testing.assert_allclose(q_max(tau_max, eps, alpha), eq21, rtol=1e-12)
    # Case 1's bound: about 2e-8 rad (Eq. 8 with Table III)
    np.testing.assert_allclose(q_max(tau_max, eps, alpha), [1.9659e-8, 2.1654e-8], rtol=1e-4)


def test_q_max_is_where_the_compensator_alone_meets_tau_max():
    """Eq. (19) at equality: tau_ms tanh(alpha q_max) = tau_max."""
    tau_max, eps, alpha = 0.7, 0.05, 3e4
    bound = q_max(tau_max, eps, alpha)
    assert (tau_max + eps) * np.tanh(alpha * bound) == pytest.approx(tau_max, rel=1e-12)


def test_alpha_for_and_eps_for_invert_eq_8():
    tau_max = np.array([1.0, 0.75, 3.0])
    accuracy = np.array([1e-6, 1e-4, 3e-3])
    alpha = alpha_for(accuracy, tau_max, eps=0.1)
    np.testing.assert_allclose(q_max(tau_max, 0.1, alpha), accuracy, rtol=1e-12)
    eps = eps_for(accuracy, tau_max, alpha=2e3)
    np.testing.assert_allclose(q_max(tau_max, eps, 2e3), accuracy, rtol=1e-9)
    with pytest.raises(ParameterError, match="accuracy"):
        alpha_for(0.0, 1.0, 0.1)
    with pytest.raises(ParameterError, match="eps"):
        alpha_for(1e-3, 1.0, -0.1)


def test_design_regulator_builds_a_controller_with_the_wanted_bound():
    params = design_regulator(1e-5, [1.0, 0.75], kp=[41.9, 40.1], kv=30.0, eps=[0.04, 0.02])
    controller = CaiSongRegulator(**params)
    np.testing.assert_allclose(controller.q_max(), 1e-5, rtol=1e-12)
    with pytest.raises(ParameterError, match="exactly one"):
        design_regulator(1e-5, 1.0, kp=1.0, kv=1.0)
    with pytest.raises(ParameterError, match="exactly one"):
        design_regulator(1e-5, 1.0, kp=1.0, kv=1.0, eps=0.1, alpha=10.0)


# ------------------------------------------------------------ sampling
def test_sampled_alpha_limit_is_the_zoh_stability_boundary():
    """Jury's test against the eigenvalues of the sampled double integrator with PD."""
    rng = np.random.default_rng(3)
    for _ in range(500):
        m, kv, kp = 10 ** rng.uniform(-2, 1), 10 ** rng.uniform(0, 2), 10 ** rng.uniform(0, 2)
        dt, tau_ms = 10 ** rng.uniform(-5, -2), rng.uniform(0.1, 3.0)
        if kv * dt >= 2 * m:
            continue
        limit = float(sampled_alpha_limit(kp, kv, tau_ms, dt))
        for alpha, stable in ((0.97 * limit, True), (1.03 * limit, False)):
            k = kp + tau_ms * alpha
            A = np.array([[1 - k * dt**2 / (2 * m), dt - kv * dt**2 / (2 * m)],
                          [-k * dt / m, 1 - kv * dt / m]])
            assert (np.max(np.abs(np.linalg.eigvals(A))) < 1) == stable


def test_design_warns_when_the_band_is_too_narrow_for_the_sampling():
    with pytest.warns(SamplingWarning, match="dt = 0.001"):
        design_regulator(2e-8, [1.0, 0.75], kp=[41.9, 40.1], kv=30.0, eps=[0.04, 0.02],
                         dt=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        design_regulator(1e-3, [1.0, 0.75], kp=[41.9, 40.1], kv=30.0, eps=[0.04, 0.02],
                         dt=1e-3)


def test_sampled_simulation_warns_and_analog_does_not():
    robot = load_robot("cai_song_2link")
    friction = make_friction("exponential_viscous", robot, **TABLE_II)
    loop, _ = regulator_loop(robot, friction, **TABLE_III)
    with pytest.warns(SamplingWarning, match="alpha = 1e\\+08"):
        simulate(loop, CASE1_Q0, [0, 0], SimulationOptions(duration=0.01, method="timestep"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(loop, CASE1_Q0, [0, 0], SimulationOptions(duration=0.01))


@pytest.mark.parametrize("factor, settles", [(0.5, True), (4.0, False)])
def test_zero_order_hold_limit_cycles_above_the_sampled_limit(factor, settles):
    """Frictionless 1 kg slider, controller held over dt = 1 ms (exact plant in between):
    below the limit the error decays far inside q_max; above it a limit cycle remains."""
    robot = load_robot("slider_1dof")
    kp, kv, eps, tau_max, dt = 100.0, 20.0, 0.1, 0.5, 1e-3
    alpha = factor * float(sampled_alpha_limit(kp, kv, tau_max + eps, dt))
    loop, controller = regulator_loop(robot, make_friction("none", robot), kp=kp, kv=kv,
                                      eps=eps, alpha=alpha, tau_max=tau_max)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SamplingWarning)
        traj = simulate(loop, [0.05], [0.0], SimulationOptions(duration=2.0, control_dt=dt))
    late = np.abs(traj.error[traj.t > 1.5, 0])
    bound = float(controller.q_max())
    if settles:
        assert late.max() < 0.05 * bound
    else:
        assert late.max() > 2 * bound
        early_half, late_half = late[: len(late) // 2].max(), late[len(late) // 2:].max()
        assert late_half > 0.8 * early_half  # not decaying: a limit cycle


# ------------------------------------------------------------ Eq. (9)
def test_lyapunov_function_by_hand_on_a_slider():
    robot = load_robot("slider_1dof")  # M = 1 kg
    c = CaiSongRegulator(kp=4.0, kv=1.0, eps=0.5, alpha=3.0, tau_max=1.5)
    c.bind(robot)
    q, v, q_ref = np.array([0.7]), np.array([-0.4]), np.array([0.2])
    e = 0.5
    expected = 0.5 * 0.4**2 + 0.5 * 4.0 * e**2 + 2.0 / 3.0 * np.log(np.cosh(3.0 * e))
    assert c.lyapunov(robot, q, v, q_ref) == pytest.approx(expected, rel=1e-14)


def test_lyapunov_function_uses_the_plant_inertia_and_survives_huge_alpha(rng):
    robot = load_robot("panda")
    c = CaiSongRegulator(kp=20.0, kv=5.0, eps=0.1, alpha=1e8, tau_max=0.5)
    c.bind(robot, model=robot.with_joint_masses(2 * robot.joint_masses))
    q = robot.neutral() + rng.uniform(-0.5, 0.5, robot.nv)
    v = rng.uniform(-1, 1, robot.nv)
    V = c.lyapunov(robot, q, v, robot.neutral())
    e = q - robot.neutral()
    # ln cosh(alpha e) / alpha -> |e| - ln 2 / alpha for alpha |e| >> 1
    expected = 0.5 * v @ robot.M(q) @ v + 0.5 * 20.0 * e @ e + 0.6 * (
        np.abs(e).sum() - robot.nv * np.log(2) / 1e8)
    assert np.isfinite(V) and V == pytest.approx(expected, rel=1e-12)
    batch = c.lyapunov(robot, np.stack([q, q]), np.stack([v, 0 * v]), robot.neutral())
    assert batch.shape == (2,) and batch[0] == pytest.approx(V, rel=1e-14) and batch[1] < V


# --------------------------------------------- Theorem 1, untuned, many arms
THEOREM1_ROBOTS = [("pendulum_1dof", 1e7, 1.5), ("cai_song_2link", 1e6, 2.0),
                   ("ur5", 1e6, 2.5), ("panda", 1e5, 2.8), ("kinova", 1e5, 2.2)]


@pytest.mark.parametrize("name, alpha, duration", THEOREM1_ROBOTS)
def test_theorem_1_holds_on_arms_nobody_tuned_for(name, alpha, duration):
    """Exact gravity, Coulomb + viscous friction with stiction above the Coulomb level,
    random gains and set-point: Eq. (9) never rises, every joint ends at rest within q_max.

    "At rest" is stuck, or (kinova's fourth joint, 1e-3 kg·m^2) sliding ever slower
    (|v| ~ 1e-16 rad/s) toward the point inside the band where the drive equals its
    Coulomb level, approached exponentially and so never crossed: a creep, not a stick.
    """
    robot = load_robot(name)
    nv = robot.nv
    rng = np.random.default_rng(7)
    a = rng.uniform(0.2, 1.0, nv)
    tau_max = a * rng.uniform(1.0, 1.5, nv)
    friction = make_friction("coulomb_viscous", robot, a=a, b=rng.uniform(0.05, 0.5, nv),
                             tau_max=tau_max)
    loop, controller = regulator_loop(robot, friction, kp=rng.uniform(10, 40, nv),
                                      kv=rng.uniform(3, 10, nv), eps=0.1 * tau_max,
                                      alpha=alpha, tau_max=tau_max)
    loop.reference = SetPoint(nv, robot.joint_names,
                              q=robot.neutral() + rng.uniform(-0.1, 0.1, nv))
    q0 = robot.neutral() + rng.uniform(-0.3, 0.3, nv)
    traj = simulate(loop, q0, np.zeros(nv), SimulationOptions(duration=duration))
    assert traj.success, traj.message
    V = metrics.lyapunov_trace(traj, controller, robot)
    assert metrics.largest_rise(V) <= 1e-12 * V[0]
    assert V[-1] < 1e-3 * V[0]
    assert np.all(traj.stuck[-1] | (np.abs(traj.v[-1]) <= 1e-12))
    assert traj.stuck[-1].sum() >= nv - 1
    assert np.all(np.abs(traj.error[-1]) <= controller.q_max())


# ------------------------------------------------------- Case 1 of the paper
@pytest.fixture(scope="module")
def case1_runs():
    robot = load_robot("cai_song_2link")
    friction = make_friction("exponential_viscous", robot, **TABLE_II)
    opts = SimulationOptions(duration=7.0)
    out = {}
    for kind, params in (("cai_song_regulator", TABLE_III),
                         ("pd_gravity", dict(kp=TABLE_III["kp"], kv=30.0))):
        controller = make_controller(kind, **params)
        controller.bind(robot)
        loop = ClosedLoop(robot, friction, controller, SetPoint(2, robot.joint_names))
        out[kind] = (simulate(loop, CASE1_Q0, [0, 0], opts), controller)
    return robot, out


def test_case1_regulator_ends_inside_q_max(case1_runs):
    robot, runs = case1_runs
    traj, controller = runs["cai_song_regulator"]
    assert traj.stuck[-1].all()
    assert np.all(np.abs(traj.error[-1]) <= controller.q_max())  # about 2e-8 rad
    V = metrics.lyapunov_trace(traj, controller, robot)
    assert metrics.largest_rise(V) <= 1e-12 * V[0]


def test_case1_pd_gravity_stops_at_the_friction_dead_band(case1_runs):
    _, runs = case1_runs
    traj, _ = runs["pd_gravity"]
    dead_band = np.array(TABLE_II["tau_max"]) / np.array(TABLE_III["kp"])
    # Eq. (46) gives slip friction -> tau_max as v -> 0: the joints creep to kp |e| = tau_max
    # from outside and stay there (within 0.4 % after 7 s, 0.03 % after 10 s)
    final = np.abs(traj.error[-1])
    assert np.all(final >= dead_band) and np.all(final <= 1.01 * dead_band)
    assert np.all(np.abs(traj.error[-1]) > 1e5 * q_max(TABLE_II["tau_max"], TABLE_III["eps"],
                                                         TABLE_III["alpha"]))
