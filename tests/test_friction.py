"""Friction models: bounded, dissipative, symmetric, vectorized, validated once."""

from __future__ import annotations

import numpy as np
import pytest

from stickslip import Robot
from stickslip.exceptions import ParameterError, UnknownNameError
from stickslip.friction import FRICTION_MODELS, GAZ_PANDA, LuGre, make_friction

# Parameters for a 2-joint robot, by model (the paper's tables where they exist).
PARAMS = {
    "coulomb": dict(a=[0.5, 0.3], tau_max=[0.8, 0.3]),
    "coulomb_viscous": dict(a=0.5, b=[0.1, 0.2], tau_max=0.7),
    "exponential": dict(tau_max=[1.0, 0.75], tau_a=[0.5, 0.325], qdot0=10.0),
    "exponential_viscous": dict(tau_max=[1.0, 0.75], tau_a=[0.5, 0.325], qdot0=10.0, k_v=5.0),
    "position_dependent": dict(a=0.5, b=0.1, c=3.0, theta=0.2),
    "cai_song_case2": dict(tau_m0=[1, 0.75], a0=[0.2, 0.15], b0=[10, 5], theta0=[0.05, 0.025],
                           qdot0=0.05, tau_a=[0.5, 0.325], tau_b=[0.5, 0.35], k_v=[0.2, 0.1],
                           a=[0.05, 0.035], b=[25, 20], theta=[0.05, 0.025]),  # Table IV
    "lugre": dict(a=0.5, tau_max=0.8),
    "stribeck": dict(a=0.5, tau_max=0.8, qdot_s=0.1, b=0.05),
    "gaz_panda": dict(phi1=[0.5, 0.8], phi2=[5.0, 9.0], phi3=[0.04, -0.02]),
    "urdf": {},
    "none": {},
}


@pytest.fixture(params=sorted(FRICTION_MODELS))
def model(request):
    robot = Robot.load("cai_song_2link")
    return make_friction(request.param, robot, **PARAMS[request.param])


def test_every_model_has_test_parameters():
    assert set(PARAMS) == set(FRICTION_MODELS)


def test_bounded_and_nonnegative(model, rng):
    q = rng.uniform(-3, 3, (200, 2))
    v = rng.uniform(-5, 5, (200, 2))
    slip = model.tau_slip(q, v)
    assert slip.shape == (200, 2) and np.all(slip >= 0) and np.all(np.isfinite(slip))
    bound = model.tau_max(q)
    assert bound.shape == (200, 2) and np.all(bound >= 0)


def test_slip_friction_dissipates(model, rng):
    """tau_friction . v <= 0 while slipping: friction never injects energy."""
    q = rng.uniform(-3, 3, (200, 2))
    v = rng.uniform(-5, 5, (200, 2))
    assert np.all(model.slip_torque(q, v) * v <= 0)


def test_odd_in_velocity_where_symmetric(model, rng):
    q = rng.uniform(-3, 3, (50, 2))
    v = rng.uniform(-5, 5, (50, 2))
    if model.symmetric:
        np.testing.assert_allclose(model.slip_torque(q, -v), -model.slip_torque(q, v))
    else:  # the Gaz sigmoid is shifted by phi3, so it is not odd
        assert not np.allclose(model.slip_torque(q, -v), -model.slip_torque(q, v))


def test_batch_parameters_broadcast():
    """Per-copy parameters with a leading batch axis (B, nv), for batch runs."""
    tau_max = np.array([[1.0, 0.75], [2.0, 1.5], [0.5, 0.4]])
    f = make_friction("coulomb_viscous", Robot.load("cai_song_2link"), a=0.5 * tau_max,
                      b=0.1, tau_max=tau_max)
    q = np.zeros((3, 2))
    np.testing.assert_allclose(f.tau_max(q), tau_max)
    np.testing.assert_allclose(f.tau_slip(q, np.ones((3, 2))), 0.5 * tau_max + 0.1)


def test_paper_models_values():
    robot = Robot.load("cai_song_2link")
    eq46 = make_friction("exponential_viscous", robot, **PARAMS["exponential_viscous"])
    v = np.array([2.0, -3.0])
    expected = np.array([1.0, 0.75]) - np.array([0.5, 0.325]) * (1 - np.exp(-np.abs(v) / 10)) \
        + 5.0 * np.abs(v)
    np.testing.assert_allclose(eq46.tau_slip(np.zeros(2), v), expected)
    np.testing.assert_allclose(eq46.tau_slip(np.zeros(2), np.zeros(2)), [1.0, 0.75])
    case2 = make_friction("cai_song_case2", robot, **PARAMS["cai_song_case2"])
    q = np.array([0.3, -0.2])
    np.testing.assert_allclose(case2.tau_max(q), [1 + 0.2 * np.sin(10 * 0.3 + 0.05),
                                                  0.75 + 0.15 * np.sin(5 * -0.2 + 0.025)])


def test_urdf_model_reads_dynamics_tag():
    slider = Robot.load("slider_1dof")
    f = make_friction("urdf", slider)
    assert f.tau_max(np.zeros(1))[0] == 0.5
    assert f.tau_slip(np.zeros(1), np.array([2.0]))[0] == pytest.approx(0.5 + 0.1 * 2.0)


def test_gaz_panda_preset_uses_published_values():
    panda = Robot.load("panda")
    f = make_friction("gaz_panda", panda)
    v = np.full(panda.nv, 0.3)
    tau = f.slip_torque(np.zeros(panda.nv), v)
    phi1, phi2, phi3 = (np.array(GAZ_PANDA[k]) for k in ("phi1", "phi2", "phi3"))
    expected = -(phi1 / (1 + np.exp(-phi2 * (0.3 + phi3))) - phi1 / (1 + np.exp(-phi2 * phi3)))
    np.testing.assert_allclose(tau[:7], expected)
    np.testing.assert_array_equal(tau[7:], 0.0)  # fingers: no published friction
    with pytest.raises(ParameterError, match="panda_joint1"):
        make_friction("gaz_panda", Robot.load("ur5"))


def test_lugre_steady_state_is_the_stribeck_curve():
    f = LuGre(a=0.5, tau_max=0.8, qdot_s=0.01)
    f.bind(1, ("j",))
    q = np.zeros(1)
    for speed in (0.002, 0.02, 0.5, -0.3):
        v = np.array([speed])
        z = f.g(v) * np.sign(v) / f.p.sigma0  # dz/dt = 0
        np.testing.assert_allclose(f.state_derivative(q, v, z), 0.0, atol=1e-12)
        np.testing.assert_allclose(f.torque(q, v, z), -np.sign(v) * f.tau_slip(q, v))


@pytest.mark.parametrize("params, match", [
    (dict(a=-0.1), "'a' must be >= 0"),
    (dict(a=0.5, tau_max=0.2), "must not be below the Coulomb level"),
    (dict(a=[0.5, 0.5, 0.5]), "3 values but the robot has nv = 2 joints \\(joint1, joint2\\)"),
    (dict(a=float("nan")), "'a' must be finite"),
    (dict(a=0.5, tau_mx=1.0), "did you mean 'tau_max'"),
    (dict(), "missing required parameter 'a'"),
])
def test_bad_parameters_name_the_culprit(params, match):
    with pytest.raises((ParameterError, UnknownNameError), match=match):
        make_friction("coulomb", Robot.load("cai_song_2link"), **params)


def test_unknown_model_lists_valid_ones():
    with pytest.raises(UnknownNameError, match="coulomb_viscous.*exponential"):
        make_friction("coulomb_viscuos")


def test_parameters_are_read_only():
    f = make_friction("coulomb", a=[0.5, 0.3])
    with pytest.raises(ValueError):
        f.p.a[0] = 1.0
