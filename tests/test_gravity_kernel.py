"""The compiled G(q) kernel against Pinocchio's computeGeneralizedGravity (the oracle)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import ROBOT_NAMES, load_robot

from stickslip import Robot
from stickslip.chain import write_chain_urdf
from stickslip.simulation.batch_terms import Pools
from stickslip.simulation.gravity_kernel import gravity_rows, pack_gravity


def _configurations(model: pin.Model, rng: np.random.Generator, n: int) -> np.ndarray:
    # beyond the joint limits too: G is defined everywhere
    return rng.uniform(-4.0, 4.0, (n, model.nq))


def _oracle(model: pin.Model, Q: np.ndarray) -> np.ndarray:
    data = model.createData()
    return np.array([pin.computeGeneralizedGravity(model, data, q) for q in Q])


def _kernel(model: pin.Model, Q: np.ndarray, threads: int = 1) -> np.ndarray:
    pack = pack_gravity(model)
    assert pack is not None
    return gravity_rows(pack, model.gravity.linear, Q, np.empty((len(Q), model.nv)), threads)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_kernel_equals_pinocchio_on_every_robot(name, rng):
    model = load_robot(name).model
    Q = _configurations(model, rng, 200)
    expected = _oracle(model, Q)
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
    urdf = tmp_path / "tilted.urdf"
    urdf.write_text("""<robot name="tilted">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0.2 -0.3" rpy="0.3 0.2 0.1"/><mass value="1.5"/>
    <inertia ixx="0.1" iyy="0.2" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><origin xyz="-0.2 0.1 0.05"/><mass value="0.7"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="r" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.5 -0.4 0.3"/><axis xyz="0.48 0.6 0.64"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="p" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0.3 0 0" rpy="0 0.7 0"/><axis xyz="0 0.6 -0.8"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
</robot>""")
    tilted = Robot.from_urdf(urdf)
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
    assert pack_gravity(floating) is None  # a free flyer is not a 1-DOF joint
    Q = np.array([pin.randomConfiguration(floating, -np.ones(floating.nq),
                                          np.ones(floating.nq)) for _ in range(20)])
    G = Pools(1).gravity(floating, Q)
    np.testing.assert_allclose(G, _oracle(floating, Q), rtol=0, atol=1e-10)
    # and the kernel's models give the same through Pools as through the oracle
    Q = _configurations(ur5.model, rng, 30)
    np.testing.assert_allclose(Pools(2).gravity(ur5.model, Q), _oracle(ur5.model, Q),
                               rtol=0, atol=1e-11)
