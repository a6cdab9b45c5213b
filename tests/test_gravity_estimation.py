"""Appendix A: breakaway measured in simulation recovers Pinocchio's G(q).

The tolerance is the one the measurement itself implies: every breakaway torque is
bisected to ``RESOLUTION`` and reported as the midpoint of its last bracket, so it is
within ``RESOLUTION / 2`` (plus the probe's 1e-6 N·m stick/slip tolerance) of the
truth, and the least-squares solve of Eq. (A4) maps that to the per-joint bound
``GravityEstimate.error_bound(q)``. The tests check the actual error against that
bound and that the bound itself is a small multiple of the resolution.
"""

from __future__ import annotations

import numpy as np
import pytest

from stickslip import ClosedLoop, Robot, Scenario, SetPoint, SimulationOptions, simulate
from stickslip.controllers import make_controller
from stickslip.exceptions import ParameterError, ScenarioError, UnknownNameError
from stickslip.friction import make_friction
from stickslip.identification.breakaway import PROBE_FLOOR, measure_breakaway
from stickslip.identification.gravity import (
    GravityRegressor,
    estimate_gravity,
    sample_configurations,
)

RESOLUTION = 1e-4
CASE1_FRICTION = dict(tau_max=[1.0, 0.75], tau_a=[0.5, 0.325], qdot0=10.0, k_v=5.0)


@pytest.fixture(scope="module")
def two_link():
    robot = Robot.load("cai_song_2link")
    friction = make_friction("exponential_viscous", robot, **CASE1_FRICTION)
    return robot, friction, estimate_gravity(robot, friction, resolution=RESOLUTION)


@pytest.fixture(scope="module")
def ur5():
    robot = Robot.load("ur5")
    friction = make_friction("coulomb", robot, a=[3.0, 4.0, 3.5, 1.0, 1.0, 0.5])
    return robot, friction, estimate_gravity(robot, friction, resolution=RESOLUTION)


def check_against_pinocchio(robot, estimate, n=100):
    qs = sample_configurations(robot, n, np.random.default_rng(7))
    error = np.array([estimate.G(q) - robot.G(q) for q in qs])
    bound = np.array([estimate.error_bound(q) for q in qs])
    assert np.all(np.abs(error) <= bound + 1e-12)
    return np.abs(error).max(), bound.max()


@pytest.mark.parametrize("name", ["cai_song_2link", "pendulum_1dof", "ur5", "panda"])
def test_regressor_reproduces_pinocchio_gravity(name, rng):
    robot = Robot.load(name)
    reg = GravityRegressor(robot)
    psi = reg.parameters(robot)
    for q in sample_configurations(robot, 20, rng):
        np.testing.assert_allclose(reg.Phi(q) @ psi, robot.G(q), atol=1e-10)
    # identifiable: full column rank over a handful of configurations
    stacked = np.vstack([reg.Phi(q) for q in sample_configurations(robot, 10, rng)])
    assert np.linalg.matrix_rank(stacked) == reg.n_parameters


def test_two_link_regressor_has_the_structure_of_eq_a2(rng):
    robot = Robot.load("cai_song_2link")
    reg = GravityRegressor(robot)
    g = 9.81
    m1, m2, l1, l2 = 4.0, 2.0, 0.5, 0.35
    psi = dict(zip(reg.names, reg.parameters(robot), strict=True))
    assert psi["g (mx(joint1) +0.5 m(joint2))"] == pytest.approx((m1 + m2) * l1 * g)  # psi1
    assert psi["g (mx(joint2))"] == pytest.approx(m2 * l2 * g)  # psi2
    assert psi["g (mz(joint1))"] == 0.0 and psi["g (mz(joint2))"] == 0.0
    q = rng.uniform(-np.pi, np.pi, 2)
    Phi = reg.Phi(q)
    i1, i2 = reg.names.index("g (mx(joint1) +0.5 m(joint2))"), reg.names.index("g (mx(joint2))")
    np.testing.assert_allclose(Phi[:, [i1, i2]],  # Eq. (A3)
                               [[np.cos(q[0]), np.cos(q.sum())], [0.0, np.cos(q.sum())]])


def test_breakaway_measured_in_simulation_brackets_gravity():
    robot = Robot.load("ur5")
    friction = make_friction("position_dependent", robot, a=2.0, b=0.5, c=3.0)
    q = np.array([0.2, -0.9, 1.1, -0.4, 0.7, 0.1])
    G, tau_max = robot.G(q), friction.tau_max(q)
    for method in ("timestep", "event"):
        for i in (1, 4):
            b = measure_breakaway(robot, friction, q, i, resolution=RESOLUTION, method=method)
            accuracy = RESOLUTION / 2 + PROBE_FLOOR
            assert abs(b.upper - (G[i] + tau_max[i])) <= accuracy  # the paper's tau_ma
            assert abs(b.lower - (G[i] - tau_max[i])) <= accuracy
            assert b.probes < 60


def test_two_link_estimate_matches_pinocchio(two_link):
    robot, friction, est = two_link
    worst, bound = check_against_pinocchio(robot, est)
    assert bound <= 5 * RESOLUTION
    truth = GravityRegressor(robot).parameters(robot)
    assert np.max(np.abs(est.psi - truth)) <= 5 * RESOLUTION
    np.testing.assert_allclose(est.tau_max_measured, np.broadcast_to([1.0, 0.75],
                                                                     est.lower.shape),
                               atol=RESOLUTION)
    assert est.condition < 10.0


def test_ur5_estimate_matches_pinocchio(ur5):
    robot, friction, est = ur5
    worst, bound = check_against_pinocchio(robot, est)
    assert bound <= 20 * RESOLUTION
    assert est.regressor.n_parameters == 10 and est.condition < 20.0


def test_one_sided_estimate_carries_the_error_of_its_prior(two_link):
    robot, friction, both = two_link
    kw = dict(configurations=both.configurations, resolution=RESOLUTION)
    exact = estimate_gravity(robot, friction, directions="positive", **kw)
    check_against_pinocchio(robot, exact)
    wrong = [1.1, 0.85]  # a prior 0.1 N·m too high on each joint
    biased = estimate_gravity(robot, friction, directions="positive", tau_max=wrong, **kw)
    robust = estimate_gravity(robot, friction, directions="both", tau_max=wrong, **kw)
    q = np.array([0.4, -0.3])
    assert np.min(np.abs(biased.G(q) - robot.G(q))) > 0.05
    assert np.all(np.abs(robust.G(q) - robot.G(q)) <= robust.error_bound(q) + 1e-12)


def test_regulator_with_the_estimate_ends_inside_q_max(two_link):
    robot, friction, est = two_link
    ctrl = make_controller("cai_song_regulator", kp=[41.9, 40.1], kv=10.0, eps=[0.04, 0.02],
                           alpha=1e8, tau_max=[1.0, 0.75])
    ctrl.bind(robot)
    ctrl.gravity_model = est
    loop = ClosedLoop(robot, friction, ctrl, SetPoint(2, robot.joint_names, q=0.0))
    traj = simulate(loop, [1.0, 0.65], [0.0, 0.0], SimulationOptions(duration=3.0,
                                                                      output_dt=0.01))
    assert traj.success and traj.stuck[-1].all()
    assert np.all(np.abs(traj.q[-1]) <= ctrl.q_max())


def test_estimation_settings_are_checked(two_link):
    robot, friction, _ = two_link
    with pytest.raises(ParameterError, match="'directions'"):
        estimate_gravity(robot, friction, directions="up")
    with pytest.raises(ParameterError, match="at least 2"):
        estimate_gravity(robot, friction, n_configs=1)
    with pytest.raises(ParameterError, match="'configurations'.*shape"):
        estimate_gravity(robot, friction, configurations=[[0.1, 0.2, 0.3]])
    with pytest.raises(ParameterError, match="'resolution' must be > 0"):
        estimate_gravity(robot, friction, resolution=0.0)
    with pytest.raises(ParameterError, match="no set-valued stiction"):
        estimate_gravity(robot, make_friction("lugre", robot, a=0.5, tau_max=1.0))
    slider = Robot.load("slider_1dof")
    with pytest.raises(ParameterError, match="nothing to estimate"):
        estimate_gravity(slider, make_friction("coulomb", slider, a=0.1))


SCENARIO = """
[robot]
name = "cai_song_2link"

[friction]
model = "coulomb"
a = [1.0, 0.75]

[controller]
type = "{type}"
kp = [41.9, 40.1]
kv = 10.0
{extra}
"""


def _scenario(**fields):
    import tomllib

    return Scenario.from_dict(tomllib.loads(SCENARIO.format(**fields)))


def test_scenario_asks_for_the_estimate():
    s = _scenario(type="pd_gravity", extra='gravity = "estimated"\n'
                  'gravity_estimation = { resolution = 1e-3, n_configs = 3, seed = 1 }')
    est = s.controller.gravity_model
    assert est is not None and len(est.configurations) == 3 and est.resolution == 1e-3
    q = np.array([0.3, 0.2])
    np.testing.assert_allclose(est.G(q), s.robot.G(q), atol=est.error_bound(q).max() + 1e-12)
    assert _scenario(type="pd_gravity", extra="").controller.gravity_model is None
    with pytest.raises(ScenarioError, match="controller 'pd' has no gravity term"):
        _scenario(type="pd", extra='gravity = "estimated"')
    with pytest.raises(ScenarioError, match="'gravity' is not"):
        _scenario(type="pd_gravity", extra="gravity_estimation = { resolution = 1e-3 }")
    with pytest.raises(UnknownNameError, match=r"\[controller\].*gravity estimation.*'resolutoin'"):
        _scenario(type="pd_gravity", extra='gravity = "estimated"\n'
                  'gravity_estimation = { resolutoin = 1e-3 }')
    with pytest.raises(UnknownNameError, match="'gravity' source 'estimate'"):
        _scenario(type="pd_gravity", extra='gravity = "estimate"')


def test_cli_run_reports_the_estimate(tmp_path):
    import json
    from pathlib import Path

    from stickslip.cli import main

    example = Path(__file__).resolve().parent.parent / "examples" / \
        "two_link_estimated_gravity.toml"
    out = tmp_path / "out"
    assert main(["run", str(example), "--out", str(out), "--quiet",
                 "--set", "simulation.duration=0.2"]) == 0
    report = json.loads((out / "summary.json").read_text())["gravity_estimate"]
    assert report["names"][0] == "g (mx(joint1) +0.5 m(joint2))"
    assert report["psi"][0] == pytest.approx(6.0 * 0.5 * 9.81, abs=report["max_error_bound"])
    assert report["max_error_bound"] < 5 * RESOLUTION and report["probes"] > 0
