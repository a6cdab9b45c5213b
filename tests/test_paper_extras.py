"""The paper's readings the toolkit offers beside its defaults: Karnopp's zero-order hold,
Appendix A as printed, the exact invariant set of Eqs. (17)-(18), beta from bounds."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from stickslip import ClosedLoop, Robot, SetPoint, SimulationOptions, simulate
from stickslip.controllers import make_controller
from stickslip.exceptions import UnknownNameError
from stickslip.friction import make_friction


def _slider_run(karnopp_control: str, dt: float = 0.01, duration: float = 0.5):
    robot = Robot.load("slider_1dof")  # unit mass, no gravity along the rail
    controller = make_controller("pd", kp=40.0, kv=3.0)
    controller.bind(robot)
    friction = make_friction("none")
    friction.bind(robot.nv, robot.joint_names)
    loop = ClosedLoop(robot, friction, controller, SetPoint(1, robot.joint_names, q=0.0))
    options = SimulationOptions(duration=duration, method="karnopp", dt=dt,
                                karnopp_control=karnopp_control)
    return simulate(loop, np.array([0.2]), np.array([0.0]), options)


def test_karnopp_hold_is_an_exact_zero_order_hold():
    # a unit mass under u_k = -kp q_k - kv v_k held over [t_k, t_k + dt): the exact sampled
    # loop is x_{k+1} = (Phi - Gamma K) x_k; RK4 is exact for a constant acceleration.
    dt, kp, kv = 0.01, 40.0, 3.0
    held = _slider_run("hold", dt)
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    Phi = expm(A * dt)
    Gamma = np.array([[dt * dt / 2], [dt]])
    closed = Phi - Gamma @ np.array([[kp, kv]])
    x = np.array([0.2, 0.0])
    expected = [x]
    for _ in range(len(held.t) - 1):
        x = closed @ x
        expected.append(x)
    expected = np.array(expected)
    assert held.control == "sampled"
    np.testing.assert_allclose(held.q[:, 0], expected[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(held.v[:, 0], expected[:, 1], rtol=0, atol=1e-12)
    staged = _slider_run("stage", dt)
    assert staged.control == "continuous"
    assert np.max(np.abs(staged.q[:, 0] - expected[:, 0])) > 1e-3  # the other reading


def test_karnopp_control_is_validated():
    with pytest.raises(UnknownNameError, match="karnopp_control"):
        SimulationOptions(method="karnopp", karnopp_control="sampled")


# ------------------------------------------------------------ Eqs. (17)-(18)
def test_invariant_radius_solves_eq18_and_lies_inside_q_max(rng):
    from stickslip.controllers import q_max
    from stickslip.controllers.invariant_set import invariant_radius

    for _ in range(50):
        kp, tau_max = rng.uniform(0.1, 100, 3), rng.uniform(0.1, 2, 3)
        eps, alpha = rng.uniform(0.01, 1, 3), 10.0 ** rng.uniform(0, 8, 3)
        rho = invariant_radius(kp, tau_max, eps, alpha)
        lhs = kp * rho + (tau_max + eps) * np.tanh(alpha * rho)  # Eq. (18) at its edge
        np.testing.assert_allclose(lhs, tau_max, rtol=1e-12)
        assert np.all(rho < q_max(tau_max, eps, alpha))
    # K_p -> 0 recovers Eq. (8), which drops the K_p |q| term (Eq. 19)
    np.testing.assert_allclose(invariant_radius(1e-12, 1.0, 0.04, 1e8),
                               q_max(1.0, 0.04, 1e8), rtol=1e-9)


def test_regulator_summary_has_the_exact_radius_beside_q_max():
    from stickslip.paper.runs import build, case_data
    from stickslip.results.summary import summarize

    scenario = build(case_data("case1"), {"simulation.duration": 0.05})
    reg = summarize(scenario.run(), scenario.controller, scenario.robot,
                    scenario.reference)["regulator"]
    rho, qm = np.array(reg["invariant_radius"]), np.array(reg["q_max"])
    # first order in K_p: Eq. (18)'s root sits below q_max by
    # K_p q_max / (alpha tau_ms sech^2(alpha q_max)), sech^2 = 1 - (tau_max / tau_ms)^2
    p = scenario.controller.p
    tau_ms = p.tau_max + p.eps
    shift = p.kp * qm / (p.alpha * tau_ms * (1.0 - (p.tau_max / tau_ms) ** 2))
    np.testing.assert_allclose(qm - rho, shift, rtol=1e-3)


# ------------------------------------------------------------ Appendix A as printed
CASE1_FRICTION = dict(tau_max=[1.0, 0.75], tau_a=[0.5, 0.325], qdot0=10.0, k_v=5.0)


def test_planar_phi_is_eq_a3(rng):
    from stickslip.identification.planar import PlanarGravityRegressor

    robot = Robot.load("cai_song_2link")
    reg = PlanarGravityRegressor(robot)
    assert reg.n_parameters == 2
    for q in rng.uniform(-np.pi, np.pi, (10, 2)):
        c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
        np.testing.assert_allclose(reg.Phi(q), [[c1, c12], [0.0, c12]], atol=1e-12)
    g = 9.81  # Eq. (A2): psi = (m12 l1 g, m2 l2 g) with m = 4, 2 kg and l = 0.5, 0.35 m
    np.testing.assert_allclose(reg.parameters(robot), [6.0 * 0.5 * g, 2.0 * 0.35 * g],
                               rtol=1e-12)


def test_a3_from_one_configuration_recovers_the_gravity_parameters():
    from stickslip.identification.gravity import estimate_gravity

    robot = Robot.load("cai_song_2link")
    friction = make_friction("exponential_viscous", robot, **CASE1_FRICTION)
    est = estimate_gravity(robot, friction, form="planar", resolution=1e-4)
    assert est.configurations.shape == (1, 2) and est.directions == "positive"  # A4 as printed
    truth = est.regressor.parameters(robot)
    np.testing.assert_allclose(est.psi, truth, rtol=1e-4)
    q = np.array([0.3, -0.7])
    assert np.all(np.abs(est.G(q) - robot.G(q)) <= est.error_bound(q) + 1e-12)


def test_planar_form_refuses_what_it_cannot_represent():
    import pinocchio as pin

    from stickslip.exceptions import ParameterError, StickslipWarning
    from stickslip.identification.planar import PlanarGravityRegressor, planar_violation

    assert "not parallel" in planar_violation(Robot.load("ur5"))
    with pytest.raises(ParameterError, match="planar arm"):
        PlanarGravityRegressor(Robot.load("ur5"))
    offset = Robot.load("cai_song_2link").copy()
    old = offset.model.inertias[1]  # link 1's mass 5 cm across the line to joint 2
    offset.model.inertias[1] = pin.Inertia(old.mass, np.array([0.5, 0.0, 0.05]), old.inertia)
    with pytest.raises(ParameterError, match="off the link line"):
        PlanarGravityRegressor(offset)
    with pytest.warns(StickslipWarning, match="assumes every body"):
        PlanarGravityRegressor(offset, on_link_line=True)


# ------------------------------------------------------------ beta from bounds (B4-B6)
def _two_link_sups():
    # the point-mass arm of Eq. (A2), l = (0.5, 0.35) m, mass errors dm = (2, 1) kg:
    # Mtilde depends on q2 only, worst at cos q2 = 1; Gtilde worst at q = 0
    l1, l2, dm1, dm2, g = 0.5, 0.35, 2.0, 1.0, 9.81
    dM = np.array([[dm1 * l1**2 + dm2 * (l1**2 + l2**2 + 2 * l1 * l2), dm2 * (l2**2 + l1 * l2)],
                   [dm2 * (l2**2 + l1 * l2), dm2 * l2**2]])
    dG = np.array([(dm1 + dm2) * g * l1 + dm2 * g * l2, dm2 * g * l2])
    return np.linalg.norm(dM, 2), np.linalg.norm(dG)


def test_beta_bounds_of_case2_match_the_closed_form():
    from stickslip.controllers.beta_bounds import beta_bounds

    robot = Robot.load("cai_song_2link")
    b = beta_bounds(robot.with_joint_masses([6.0, 3.0]), [robot], n_samples=400, seed=3)
    sup_M, sup_G = _two_link_sups()
    # a sampled maximum never exceeds the supremum; 400 samples come within 2 % of it here
    assert 0.98 * sup_M <= b.sup_M <= sup_M + 1e-12
    assert 0.98 * sup_G <= b.sup_G <= sup_G + 1e-12
    # Ctilde = dm2 l1 l2 sin q2 [[-u2, -(u1 + u2)], [u1, 0]]: its largest norm over unit u
    u = np.stack([np.cos(th := np.linspace(0, np.pi, 20001)), np.sin(th)], axis=1)
    norms = [np.linalg.norm([[-a2, -(a1 + a2)], [a1, 0.0]], 2) for a1, a2 in u]
    sup_C = 1.0 * 0.5 * 0.35 * max(norms)
    assert 0.95 * sup_C <= b.sup_C <= sup_C + 1e-9
    assert b.beta == pytest.approx((b.sup_M, b.sup_C, b.sup_G))


def test_beta_bounds_over_a_mass_box_cover_its_interior(rng):
    from stickslip.controllers.beta_bounds import beta_bounds

    robot = Robot.load("cai_song_2link")
    nominal = robot.with_joint_masses([6.0, 3.0])
    box = [[3.0, 5.0], [1.5, 2.5]]
    corners = beta_bounds(nominal, mass_ranges=box, n_samples=100, seed=1)
    inside = [robot.with_joint_masses(rng.uniform([3.0, 1.5], [5.0, 2.5])) for _ in range(5)]
    interior = beta_bounds(nominal, inside, n_samples=100, seed=1)  # the same samples
    for a, b in ((corners.sup_M, interior.sup_M), (corners.sup_C, interior.sup_C),
                 (corners.sup_G, interior.sup_G)):
        assert a >= b - 1e-12
    assert corners.sampling["n_plants"] == 4
    from stickslip.exceptions import ParameterError

    with pytest.raises(ParameterError, match="exactly one"):
        beta_bounds(nominal)


def test_gravity_estimation_form_is_validated():
    from stickslip.exceptions import ParameterError
    from stickslip.identification.gravity import estimate_gravity

    robot = Robot.load("cai_song_2link")
    friction = make_friction("exponential_viscous", robot, **CASE1_FRICTION)
    with pytest.raises(ParameterError, match="'form' must be one of general, planar"):
        estimate_gravity(robot, friction, form="printed")


def test_overshoot_of_a_damped_oscillator():
    from stickslip import metrics

    traj = _slider_run("stage", dt=0.01, duration=1.5)  # unit mass, kp = 40, kv = 3
    zeta = 3.0 / (2.0 * np.sqrt(40.0))
    peak = 0.2 * np.exp(-np.pi * zeta / np.sqrt(1.0 - zeta**2))  # first overshoot of e(0) = 0.2
    # sampled every 10 ms, the peak is missed by at most (omega_d dt / 2)^2 / 2 = 5e-4 relative
    assert metrics.overshoot(traj)[0] == pytest.approx(peak, rel=2e-3)
    # it crosses into |e| < 0.05 early, swings out to the overshoot at t = pi / omega_d, and
    # stays in after it (the next peak, 0.2 exp(-2 pi zeta / sqrt(1 - zeta^2)) = 0.043, is in)
    t_peak = np.pi / (np.sqrt(40.0) * np.sqrt(1.0 - zeta**2))
    assert metrics.arrival_time(traj, 0.05)[0] < 0.3 < t_peak < metrics.settling_time(
        traj, band=0.05)[0]
