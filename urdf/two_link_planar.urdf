<?xml version="1.0"?>
<!-- The arm of Zhan, Huang, Yang (2021), Table 1: two 0.5 m / 5 kg uniform rods (I = m l^2/12), vertical joint axes, effort limit 6 N.m. The arm moves in the horizontal plane z = 0. -->
<robot name="two_link_planar">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="joint_grey"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="link_blue"><color rgba="0.15 0.4 0.8 1"/></material>
  <material name="link_orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <material name="link_green"><color rgba="0.2 0.7 0.3 1"/></material>
  <material name="ee_red"><color rgba="0.9 0.1 0.1 1"/></material>
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.06"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.0015625" ixy="0" ixz="0" iyy="0.10416666666666667" iyz="0" izz="0.10416666666666667"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.05 0.05"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.06"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="6" velocity="20"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.0015625" ixy="0" ixz="0" iyy="0.10416666666666667" iyz="0" izz="0.10416666666666667"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5 0.05 0.05"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.06"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="6" velocity="20"/>
  </joint>
  <!-- End effector: a massless sphere; its centre is the model's end-effector point. -->
  <link name="ee_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="ee_red"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="ee_joint" type="fixed">
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <parent link="link2"/>
    <child link="ee_link"/>
  </joint>
</robot>
