<?xml version="1.0"?>
<!--
  arm7: a 7-joint arm with the kinematics and identified dynamics of the
  Franka Emika Panda, a gripper (hand + two prismatic fingers) and a fixed
  `tool` frame (the gripper's TCP). Primitive shapes only (no meshes); each visual is also a
  <collision> element (robot.link_collisions).
  Load it with the tip `tool` (robot.tip = "tool", or inspect's tip
  option): the fingers
  are then locked at 0 and their mass rides on joint 7's body.

  Kinematics: Franka's modified (Craig) Denavit-Hartenberg table, per joint
  (a [m], d [m], alpha [rad]):
    J1 (0, 0.333, 0)      J2 (0, 0, -pi/2)        J3 (0, 0.316, pi/2)
    J4 (0.0825, 0, pi/2)  J5 (-0.0825, 0.384, -pi/2)
    J6 (0, 0, pi/2)       J7 (0.088, 0, pi/2)      flange (0, 0.107, 0)
  as written in Franka's documentation ("Robot and interface specifications",
  frankaemika.github.io/docs/control_parameters.html) and in
  marcocognetti/FrankaEmikaPandaDynModel, matlab/utils/Load_Franka_DH.m.
  Each row is Rx(alpha) Tx(a) Rz(q) Tz(d), i.e. the URDF joint origin
  xyz = (a, -sin(alpha) d, cos(alpha) d), rpy = (alpha, 0, 0), axis z; the
  same origins as frankaemika/franka_ros franka_description/robots/common/
  franka_arm.xacro. The hand sits on the flange turned by -pi/4 about z, the
  finger joints 0.0584 m above the hand along its z, and the TCP 0.1034 m above
  the flange along its z (franka_ros franka_description/robots/common/
  franka_robot.xacro and franka_hand.xacro).

  Joint limits (position [rad], velocity [rad/s], torque [N m]): Franka's
  datasheet, as in franka_ros franka_description/robots/panda/joint_limits.yaml.
  Fingers: 0 .. 0.04 m each, 100 N, 0.2 m/s (franka_hand.xacro).

  Inertial parameters of links 1-7 (mass, centre of mass in the link frame,
  inertia tensor about the centre of mass with the link frame's axes): the
  feasible identified set of C. Gaz, M. Cognetti, A. Oliva, P. Robuffo
  Giordano, A. De Luca, "Dynamic Identification of the Franka Emika Panda
  Robot With Retrieval of Feasible Parameters Using Penalty-Based
  Optimization", IEEE RA-L 4(4):4147-4154, 2019, supplementary material
  Tables VIII and IX (column p-hat), as transcribed by the authors in
  marcocognetti/FrankaEmikaPandaDynModel, matlab/ConvertDynPars2VREP/
  DynPars2VREP.m, and by Franka in franka_ros franka_description/robots/
  common/inertial.yaml (the three agree digit for digit, except below).
  The paper lists link 1's centre of mass z as "don't care" (it does not
  enter the joint torques) and DynPars2VREP.m puts 0; the value here,
  -0.04762 m, is franka_ros's.
  Link 0 (welded to the world: its mass never enters the dynamics), the hand
  (0.73 kg) and the fingers (0.015 kg each) are not in the paper; their
  values are franka_ros's inertial.yaml, which says itself that they are not
  official.
  Every tensor is positive definite and satisfies the triangle inequality
  (checked: smallest eigenvalues 8.5e-3, 2.7e-3, 1.2e-3, 1.1e-2, 8.0e-3,
  1.6e-3, 4.5e-3 kg m^2 for links 1-7); nothing was changed.
  No joint damping or friction is modelled (the paper's friction model is not
  a URDF <dynamics> damping).
-->
<robot name="arm7">
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="red"><color rgba="0.9 0.1 0.1 1"/></material>

  <link name="link0">
    <inertial>
      <origin xyz="-0.041018 -0.00014 0.049974" rpy="0 0 0"/>
      <mass value="0.629769"/>
      <inertia ixx="0.00315" ixy="8.2904e-07" ixz="0.00015" iyy="0.00388" iyz="8.2299e-06" izz="0.004285"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.1"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.1"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.08 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.12 0.14 0.1"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="-0.08 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.12 0.14 0.1"/></geometry>
    </collision>
  </link>

  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <parent link="link0"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.003875 0.002081 -0.04762" rpy="0 0 0"/>
      <mass value="4.970684"/>
      <inertia ixx="0.70337" ixy="-0.000139" ixz="0.006772" iyy="0.70661" iyz="0.019169" izz="0.009117"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1665" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.233"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1665" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.233"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>

  <joint name="joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="-0.003141 -0.02872 0.003495" rpy="0 0 0"/>
      <mass value="0.646926"/>
      <inertia ixx="0.007962" ixy="-0.003925" ixz="0.010254" iyy="0.02811" iyz="0.000704" izz="0.025995"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.12 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 -0.12 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.027518 0.039252 -0.066502" rpy="0 0 0"/>
      <mass value="3.228604"/>
      <inertia ixx="0.037242" ixy="-0.004761" ixz="-0.011396" iyy="0.036155" iyz="-0.012805" izz="0.01083"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.058" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.116"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.058" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.116"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <geometry><box size="0.09 0.1 0.1"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <geometry><box size="0.09 0.1 0.1"/></geometry>
    </collision>
  </link>

  <joint name="joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="-0.05317 0.104419 0.027454" rpy="0 0 0"/>
      <mass value="3.587895"/>
      <inertia ixx="0.025853" ixy="0.007796" ixz="-0.001332" iyy="0.019552" iyz="0.008641" izz="0.028323"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.04 0.07 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.14 0.1"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="-0.04 0.07 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.14 0.1"/></geometry>
    </collision>
  </link>

  <joint name="joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="link4"/>
    <child link="link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="-0.011953 0.041065 -0.038437" rpy="0 0 0"/>
      <mass value="1.225946"/>
      <inertia ixx="0.035549" ixy="-0.002117" ixz="-0.004037" iyy="0.029474" iyz="0.000229" izz="0.008627"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.15"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.15"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0.07 -0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.18"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0.07 -0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.18"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </collision>
  </link>

  <joint name="joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link5"/>
    <child link="link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.060149 -0.014117 -0.010517" rpy="0 0 0"/>
      <mass value="1.666555"/>
      <inertia ixx="0.001964" ixy="0.000109" ixz="-0.001158" iyy="0.004354" iyz="0.000341" izz="0.005433"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.08"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <geometry><box size="0.08 0.09 0.09"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <geometry><box size="0.08 0.09 0.09"/></geometry>
    </collision>
  </link>

  <joint name="joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link6"/>
    <child link="link7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0.010517 -0.004252 0.061597" rpy="0 0 0"/>
      <mass value="0.735522"/>
      <inertia ixx="0.012516" ixy="-0.000428" ixz="-0.001196" iyy="0.010027" iyz="-0.000741" izz="0.004815"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.14"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.14"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.042 0.042 0.082" rpy="0 0 0.7853981633974483"/>
      <geometry><box size="0.05 0.04 0.04"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.042 0.042 0.082" rpy="0 0 0.7853981633974483"/>
      <geometry><box size="0.05 0.04 0.04"/></geometry>
    </collision>
  </link>

  <!-- The flange: 0.107 m along joint 7's axis (the DH table's last row). -->
  <joint name="joint8" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
    <parent link="link7"/>
    <child link="link8"/>
  </joint>
  <link name="link8">
    <visual>
      <origin xyz="0 0 -0.004" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.008"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.004" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.008"/></geometry>
    </collision>
  </link>

  <!-- The hand, on the flange turned by -pi/4 about z. -->
  <joint name="hand_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
    <parent link="link8"/>
    <child link="hand"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="-0.01 0 0.03" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0017"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.006" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.012"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.006" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.012"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.037" rpy="0 0 0"/>
      <geometry><box size="0.06 0.2 0.05"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.037" rpy="0 0 0"/>
      <geometry><box size="0.06 0.2 0.05"/></geometry>
    </collision>
  </link>

  <!-- Two fingers, each sliding 0 .. 0.04 m away from the hand's centre
       plane (the second mirrors the first, as on the real gripper). -->
  <joint name="finger_joint1" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <parent link="hand"/>
    <child link="leftfinger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
  </joint>
  <link name="leftfinger">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-06" ixy="0" ixz="0" iyy="2.375e-06" iyz="0" izz="7.5e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 0.009 0.027" rpy="0 0 0"/>
      <geometry><box size="0.018 0.016 0.054"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0.009 0.027" rpy="0 0 0"/>
      <geometry><box size="0.018 0.016 0.054"/></geometry>
    </collision>
  </link>

  <joint name="finger_joint2" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <parent link="hand"/>
    <child link="rightfinger"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
    <mimic joint="finger_joint1"/>
  </joint>
  <link name="rightfinger">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="2.375e-06" ixy="0" ixz="0" iyy="2.375e-06" iyz="0" izz="7.5e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.009 0.027" rpy="0 0 0"/>
      <geometry><box size="0.018 0.016 0.054"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 -0.009 0.027" rpy="0 0 0"/>
      <geometry><box size="0.018 0.016 0.054"/></geometry>
    </collision>
  </link>

  <!-- The tool centre point: 0.1034 m above the flange along its z, between
       the fingertips; its sphere is the arm's contact with the world. -->
  <joint name="tool_joint" type="fixed">
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
    <parent link="hand"/>
    <child link="tool"/>
  </joint>
  <link name="tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="red"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
  </link>
</robot>
