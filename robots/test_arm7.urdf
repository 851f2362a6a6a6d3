<?xml version="1.0"?>
<!--
  test_arm7: a simple, made-up 7-joint serial arm for kitt's tests (not a real robot).
  It differs from the LWR on purpose: joint axes along x, y and z (one of them negative), joint
  origins with rotations (rpy), an inertial frame rotated against its link frame, a base that is
  not the URDF root, and a fixed tool link after the last joint (folded into the last body).
  Masses are of a light 1 m arm (about 10 kg moving mass); the inertias are those of boxes
  about their centres of mass.
-->
<robot name="test_arm7">
  <link name="world"/>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="150" velocity="2.0"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0 0.01 0.1" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.012" iyy="0.012" izz="0.004" ixy="0" ixz="0" iyz="0.0005"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="150" velocity="2.0"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0.01 0 0.15" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="0.02" iyy="0.021" izz="0.003" ixy="0.0001" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="j3" type="revolute">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0 0 0.3" rpy="0.3 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.5" upper="2.5" effort="80" velocity="2.5"/>
  </joint>
  <link name="l3">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0.4 0.2"/>
      <mass value="1.8"/>
      <inertia ixx="0.009" iyy="0.008" izz="0.002" ixy="0" ixz="0.0002" iyz="0"/>
    </inertial>
  </link>
  <joint name="j4" type="revolute">
    <parent link="l3"/>
    <child link="l4"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.2" upper="2.2" effort="80" velocity="2.5"/>
  </joint>
  <link name="l4">
    <inertial>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.007" iyy="0.007" izz="0.0015" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="j5" type="revolute">
    <parent link="l4"/>
    <child link="l5"/>
    <origin xyz="0 0 0.2" rpy="0 0.2 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="40" velocity="3.0"/>
  </joint>
  <link name="l5">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.002" iyy="0.002" izz="0.001" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="j6" type="revolute">
    <parent link="l5"/>
    <child link="l6"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.0" upper="2.0" effort="20" velocity="3.0"/>
  </joint>
  <link name="l6">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.0006" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="j7" type="revolute">
    <parent link="l6"/>
    <child link="l7"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="20" velocity="3.0"/>
  </joint>
  <link name="l7">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002" iyy="0.0002" izz="0.0002" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="l7"/>
    <child link="tool"/>
    <origin xyz="0 0 0.06" rpy="0 0 0.5"/>
  </joint>
  <link name="tool">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
</robot>
