<robot name="tilted">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0.2 -0.3" rpy="0.3 0.2 0.1"/><mass value="1.5"/>
    <inertia ixx="0.1" iyy="0.2" izz="0.3" ixy="0.01" ixz="-0.02" iyz="0.015"/></inertial></link>
  <link name="b"><inertial><origin xyz="-0.2 0.1 0.05"/><mass value="0.7"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="r" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.5 -0.4 0.3"/><axis xyz="0.48 0.6 0.64"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="p" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0.3 0 0" rpy="0 0.7 0"/><axis xyz="0 0.6 -0.8"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
</robot>
