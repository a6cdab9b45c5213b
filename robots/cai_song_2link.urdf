<?xml version="1.0"?>
<!--
  The two-link arm of Cai & Song (1994), Section 5 and Appendix A:
  point masses m1 = 4 kg and m2 = 2 kg at the distal ends of links of length
  l1 = 0.5 m and l2 = 0.35 m, moving in the vertical x-z plane (gravity along -z).
  Both joints turn about -y, so q = 0 is the horizontal and positive q raises the
  link: G(q) = [(m1 + m2) g l1 cos q1 + m2 g l2 cos(q1 + q2), m2 g l2 cos(q1 + q2)] (Eq. A2).
  The <dynamics> values are Table II's breakaway torques and viscous coefficients,
  used only when a scenario asks for model = "urdf".
  Visual shapes are drawn from the links; they carry no mass.
-->
<robot name="cai_song_2link">
  <link name="base_link">
    <visual>
      <geometry><box size="0.08 0.08 0.08"/></geometry>
      <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="100"/>
    <dynamics damping="5.0" friction="1.0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="dark"><color rgba="0.15 0.15 0.2 1"/></material>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="100"/>
    <dynamics damping="5.0" friction="0.75"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.35 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.015" length="0.35"/></geometry>
      <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.35 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="dark"><color rgba="0.15 0.15 0.2 1"/></material>
    </visual>
  </link>
</robot>
