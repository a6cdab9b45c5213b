<?xml version="1.0"?>
<!--
  A 1-DOF test rig: a 1 kg point mass on a massless rod of 0.5 m, turning about -y
  in the vertical x-z plane; q = 0 is the horizontal, so G(q) = m g l cos q.
-->
<robot name="pendulum_1dof">
  <link name="base_link">
    <visual>
      <geometry><box size="0.06 0.06 0.06"/></geometry>
      <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
    </visual>
  </link>

  <joint name="pivot" type="revolute">
    <parent link="base_link"/>
    <child link="rod"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="100"/>
    <dynamics damping="0.05" friction="0.3"/>
  </joint>

  <link name="rod">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.01" length="0.5"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"><color rgba="0.15 0.15 0.2 1"/></material>
    </visual>
  </link>
</robot>
