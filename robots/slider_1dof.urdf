<?xml version="1.0"?>
<!--
  A 1-DOF test rig: a 1 kg block on a horizontal prismatic joint along x, so gravity
  does not act along the joint. With a "pd" controller (kp = k, kv = 0) it is the
  mass-spring with Coulomb friction whose closed-form answer the tests use.
  <dynamics> gives a Coulomb level and a viscous coefficient for model = "urdf".
-->
<robot name="slider_1dof">
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="2.0 0.1 0.02"/></geometry>
      <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
    </visual>
  </link>

  <joint name="slide" type="prismatic">
    <parent link="base_link"/>
    <child link="block"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="1000" velocity="100"/>
    <dynamics damping="0.1" friction="0.5"/>
  </joint>

  <link name="block">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual>
      <geometry><box size="0.1 0.08 0.04"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
  </link>
</robot>
