"""Robot loading and Pinocchio dynamics: closed forms and the properties the paper uses."""

from __future__ import annotations

import numpy as np
import pytest

from stickslip import Robot
from stickslip.exceptions import UnknownNameError, URDFError, URDFNotFoundError
from stickslip.robot.catalog import robots_dir

M1, M2, L1, L2, GRAV = 4.0, 2.0, 0.5, 0.35, 9.81


def two_link_closed_form(q, v):
    """M, C, G of the paper's arm (point masses at the link ends, q from the horizontal)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m11 = (M1 + M2) * L1**2 + M2 * L2**2 + 2 * M2 * L1 * L2 * c2
    m12 = M2 * L2**2 + M2 * L1 * L2 * c2
    M = np.array([[m11, m12], [m12, M2 * L2**2]])
    h = M2 * L1 * L2 * s2
    C = np.array([[-h * v[1], -h * (v[0] + v[1])], [h * v[0], 0.0]])
    G = np.array([(M1 + M2) * GRAV * L1 * np.cos(q[0]) + M2 * GRAV * L2 * np.cos(q[0] + q[1]),
                  M2 * GRAV * L2 * np.cos(q[0] + q[1])])  # Eq. (A2)
    return M, C, G


def random_state(robot, rng):
    return (rng.uniform(-2, 2, robot.nv), rng.uniform(-3, 3, robot.nv),
            rng.uniform(-5, 5, robot.nv))


def test_two_link_matches_closed_form(rng):
    robot = Robot.load("cai_song_2link")
    for _ in range(20):
        q, v, _ = random_state(robot, rng)
        M, C, G = two_link_closed_form(q, v)
        np.testing.assert_allclose(robot.M(q), M, atol=1e-12)
        np.testing.assert_allclose(robot.C(q, v) @ v, C @ v, atol=1e-12)
        np.testing.assert_allclose(robot.G(q), G, atol=1e-12)
        np.testing.assert_allclose(robot.nle(q, v), C @ v + G, atol=1e-12)


def test_pendulum_gravity_from_horizontal():
    robot = Robot.load("pendulum_1dof")
    for angle in (0.0, 0.4, np.pi / 2, -1.0):
        assert robot.G(np.array([angle]))[0] == pytest.approx(1.0 * GRAV * 0.5 * np.cos(angle))


def test_mass_matrix_symmetric_positive_definite(robot, rng):
    for _ in range(5):
        q, _, _ = random_state(robot, rng)
        M = robot.M(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
        np.testing.assert_allclose(robot.Minv(q) @ M, np.eye(robot.nv), atol=1e-8)


def test_inverse_dynamics_identity(robot, rng):
    """M a + C v + G equals Pinocchio's RNEA, the oracle."""
    for _ in range(5):
        q, v, a = random_state(robot, rng)
        lhs = robot.M(q) @ a + robot.C(q, v) @ v + robot.G(q)
        np.testing.assert_allclose(lhs, robot.rnea(q, v, a), atol=1e-9, rtol=1e-9)
        np.testing.assert_allclose(robot.aba(q, v, robot.rnea(q, v, a)), a, atol=1e-7)


def test_mdot_minus_2c_is_skew(robot, rng):
    """Section 3.3 relies on q'(Mdot - 2C)q' = 0; Pinocchio's C makes Mdot - 2C skew."""
    h = 1e-6
    for _ in range(3):
        q, v, _ = random_state(robot, rng)
        mdot = (robot.M(q + h * v) - robot.M(q - h * v)) / (2 * h)
        N = mdot - 2 * robot.C(q, v)
        scale = 1.0 + np.abs(mdot).max()
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6 * scale)


def test_load_by_path_stem_and_erd_name(tmp_path):
    by_stem = Robot.load("cai_song_2link")
    by_path = Robot.load(robots_dir() / "cai_song_2link.urdf")
    assert by_stem.nv == by_path.nv == 2
    assert by_stem.joint_names == ("joint1", "joint2")
    ur5 = Robot.load("ur5")
    assert ur5.nv == 6 and ur5.source.origin == "example-robot-data"


def test_continuous_joints_become_unbounded_revolute():
    kinova = Robot.load("kinova")  # three continuous joints in its URDF
    assert kinova.nq == kinova.nv == 6


def test_gravity_is_settable():
    robot = Robot.load("pendulum_1dof", gravity=[0, 0, -1.62])
    assert robot.G(np.zeros(1))[0] == pytest.approx(1.62 * 0.5)


def test_unknown_robot_lists_choices():
    with pytest.raises(UnknownNameError, match="cai_song_2link.*ur5|ur5.*cai_song_2link"):
        Robot.load("ur55")


def test_missing_and_broken_urdf(tmp_path):
    with pytest.raises(URDFNotFoundError, match="nope.urdf"):
        Robot.load(tmp_path / "nope.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(URDFError, match="broken.urdf.*not valid XML"):
        Robot.load(broken)
    floating = tmp_path / "floating.urdf"
    floating.write_text("<robot name='f'><link name='a'/><link name='b'/>"
                        "<joint name='j' type='floating'><parent link='a'/><child link='b'/>"
                        "</joint></robot>")
    with pytest.raises(URDFError, match="'j' is a floating joint.*fixed_base = true"):
        Robot.load(floating)


def test_with_joint_masses_scales_bodies():
    robot = Robot.load("cai_song_2link")
    nominal = robot.with_joint_masses([6.0, 3.0])
    np.testing.assert_allclose(nominal.joint_masses, [6.0, 3.0])
    np.testing.assert_allclose(robot.joint_masses, [4.0, 2.0])  # plant untouched
    q = np.array([0.2, 0.4])
    np.testing.assert_allclose(nominal.G(q), 1.5 * robot.G(q))
