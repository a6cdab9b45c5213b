"""The compiled G(q) and M(q)^-1 kernels against Pinocchio (the oracle):
computeGeneralizedGravity, crba and computeMinverse."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import ROBOT_NAMES, load_robot

from stickslip import Robot
from stickslip.robot.chain import write_chain_urdf
from stickslip.simulation.batch_terms import Pools
from stickslip.simulation.tree_kernel import gravity_rows, inverse_inertia_many, pack_tree

# a revolute and a prismatic joint about tilted axes, with off-centre, rotated inertias
TILTED = Path(__file__).parent / "data" / "tilted.urdf"


def _configurations(model: pin.Model, rng: np.random.Generator, n: int) -> np.ndarray:
    # beyond the joint limits too: G is defined everywhere
    return rng.uniform(-4.0, 4.0, (n, model.nq))


def _oracle(model: pin.Model, Q: np.ndarray) -> np.ndarray:
    data = model.createData()
    return np.array([pin.computeGeneralizedGravity(model, data, q) for q in Q])


def _kernel(model: pin.Model, Q: np.ndarray, threads: int = 1) -> np.ndarray:
    pack = pack_tree(model)
    assert pack is not None
    return gravity_rows(pack, model.gravity.linear, Q, np.empty((len(Q), model.nv)), threads)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_kernel_equals_pinocchio_on_every_robot(name, rng):
    robot = load_robot(name)
    model = robot.model
    Q = _configurations(model, rng, 200)
    expected = _oracle(model, Q)
    if robot.mimic_joints:  # the kernel declines mimic joints; Pools falls back to RNEA
        assert pack_tree(model) is None
        np.testing.assert_allclose(Pools(1).gravity(model, Q), expected, rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(expected).max()))
        return
    scale = max(1.0, np.abs(expected).max())
    np.testing.assert_allclose(_kernel(model, Q), expected, rtol=0, atol=1e-12 * scale)


def test_kernel_follows_the_gravity_vector_at_the_call(rng):
    robot = Robot.load("cai_song_2link")  # its own copy: the gravity changes here
    Q = _configurations(robot.model, rng, 50)
    for g in ([0.0, 0.0, -9.81], [3.0, -2.0, 1.0], [0.0, 0.0, 0.0]):
        robot.set_gravity(g)
        np.testing.assert_allclose(_kernel(robot.model, Q), _oracle(robot.model, Q),
                                   rtol=0, atol=1e-12)


def test_kernel_on_a_32_joint_chain_and_unaligned_axes(tmp_path, rng):
    chain = Robot.from_urdf(write_chain_urdf(32, tmp_path), name="chain32")
    Q = _configurations(chain.model, rng, 20)
    expected = _oracle(chain.model, Q)
    np.testing.assert_allclose(_kernel(chain.model, Q), expected, rtol=0,
                               atol=1e-11 * np.abs(expected).max())
    # a revolute and a prismatic joint about tilted axes, off-centre masses
    tilted = Robot.from_urdf(TILTED)
    kinds = [j.shortname() for j in tilted.model.joints][1:]
    assert kinds == ["JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"]
    Q = _configurations(tilted.model, rng, 100)
    np.testing.assert_allclose(_kernel(tilted.model, Q), _oracle(tilted.model, Q),
                               rtol=0, atol=1e-12)


def test_threads_split_the_rows_without_changing_them(rng):
    model = load_robot("ur5").model
    Q = _configurations(model, rng, 1001)
    assert np.array_equal(_kernel(model, Q, threads=2), _kernel(model, Q, threads=1))


def test_other_joints_are_declined_and_pools_fall_back_to_rnea(rng):
    ur5 = load_robot("ur5")
    floating = pin.buildModelFromUrdf(str(ur5.source.urdf), pin.JointModelFreeFlyer())
    assert pack_tree(floating) is None  # a free flyer is not a 1-DOF joint
    Q = np.array([pin.normalize(floating, rng.uniform(-1.0, 1.0, floating.nq))
                  for _ in range(20)])  # seeded; normalize makes the quaternion a unit one
    G = Pools(1).gravity(floating, Q)
    np.testing.assert_allclose(G, _oracle(floating, Q), rtol=0, atol=1e-10)
    # and the kernel's models give the same through Pools as through the oracle
    Q = _configurations(ur5.model, rng, 30)
    np.testing.assert_allclose(Pools(2).gravity(ur5.model, Q), _oracle(ur5.model, Q),
                               rtol=0, atol=1e-11)


def _inverse_inertia(model: pin.Model, Q: np.ndarray, rows=None) -> tuple[np.ndarray, np.ndarray]:
    pack = pack_tree(model)
    assert pack is not None
    rows = np.arange(len(Q)) if rows is None else np.asarray(rows)
    Minv, ok = np.empty((len(rows), model.nv, model.nv)), np.zeros(len(rows), bool)
    inverse_inertia_many(*pack, Q, rows, Minv, ok)
    return Minv, ok


def _pinocchio_minv(model: pin.Model, Q: np.ndarray) -> np.ndarray:
    data = model.createData()
    out = []
    for q in Q:
        upper = np.triu(pin.computeMinverse(model, data, q))  # Pinocchio fills the upper
        out.append(upper + np.triu(upper, 1).T)
    return np.array(out)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_inverse_inertia_equals_pinocchio_on_every_robot(name, rng):
    robot = load_robot(name)
    model = robot.model
    if robot.mimic_joints:  # declined: computeMinverse does not support mimic joints either
        assert pack_tree(model) is None
        return
    Q = _configurations(model, rng, 100)
    Minv, ok = _inverse_inertia(model, Q)
    assert ok.all()
    expected = _pinocchio_minv(model, Q)
    np.testing.assert_allclose(Minv, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    # and M itself, from the inverse, against CRBA
    data = model.createData()
    M = pin.crba(model, data, Q[0])
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(np.linalg.inv(Minv[0]), M, rtol=0, atol=1e-9 * np.abs(M).max())


def test_inverse_inertia_of_chosen_rows_with_armature_and_tilted_axes(tmp_path, rng):
    model = Robot.from_urdf(write_chain_urdf(32, tmp_path), name="chain32").model.copy()
    model.armature = rng.uniform(0.0, 0.5, model.nv)  # rotor inertia on the diagonal
    Q = _configurations(model, rng, 10)
    Minv, ok = _inverse_inertia(model, Q, rows=[7, 2, 2])
    assert ok.all()
    expected = _pinocchio_minv(model, Q[[7, 2, 2]])
    np.testing.assert_allclose(Minv, expected, rtol=0, atol=1e-8 * np.abs(expected).max())
    tilted = Robot.from_urdf(TILTED).model
    Q = _configurations(tilted, rng, 50)
    np.testing.assert_allclose(_inverse_inertia(tilted, Q)[0], _pinocchio_minv(tilted, Q),
                               rtol=0, atol=1e-10)


def test_a_massless_configuration_is_reported_not_inverted(rng):
    model = load_robot("ur5").model.copy()
    for i in range(1, model.njoints):  # nothing moves any mass or inertia
        model.inertias[i] = pin.Inertia.Zero()
    Minv, ok = _inverse_inertia(model, _configurations(model, rng, 3))
    assert not ok.any()
