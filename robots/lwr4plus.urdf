<?xml version="1.0"?>
<!--
  KUKA LWR 4+ (7 revolute joints A1..A7), written for kitt from published parameters.

  Kinematics: every joint origin has rpy = 0, so at q = 0 all link frames are parallel to the
  base frame and the arm points straight up. Axis offsets (m): base to A1 0.102, A1 to A2 0.2085,
  A2 to A3 0.1915, A3 to A4 0.2085, A4 to A5 0.1915, A5 to A6 0.1985, A6 to flange 0.078; so A2 is
  at 0.3105, A4 at 0.7105, A6 at 1.1005 and the flange at 1.1785 above the mounting plane. Axes
  A1 z, A2 -y, A3 z, A4 +y, A5 z, A6 -y, A7 z. This agrees with the standard DH table
  (a = 0; alpha = +90, -90, -90, +90, +90, -90, 0 deg; d = 0.3105, 0, 0.4, 0, 0.39, 0, 0.078 m);
  tests/unit/core/lwr_model_test.cpp checks the agreement at random configurations.
  Sources: the kinematics of the kuka-isir/rtt_lwr lwr_description URDF (commit de7c1f5), the
  DH tables of dqrobotics KukaLwr4Robot and Corke's mdl_LWR (Gaz, Flacco, De Luca, ICRA 2014).

  Limits: positions +-170 deg (A1, A3, A5, A7) and +-120 deg (A2, A4, A6); velocities 110, 110,
  128, 128, 204, 184, 184 deg/s; torques 176, 176, 100, 100, 100, 38, 38 Nm: the values quoted
  from KUKA's LBR 4+ data sheet in the CentroEPiaggio/kuka-lwr lwr_description xacro.

  Inertias: CAD values (mass kg, centre of mass m in the link frame, inertia kg m^2 about the
  centre of mass in link axes) of the kuka-isir/rtt_lwr lwr_description xacro (commit de7c1f5).
  They are the links only: the real joints add drive inertia, not modelled here.
-->
<robot name="kuka_lwr4plus">
  <link name="world"/>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="link_0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="link_0">
    <inertial>
      <origin xyz="-0.0006385 5e-06 0.048229" rpy="0 0 0"/>
      <mass value="1.21032"/>
      <inertia ixx="0.0026256" iyy="0.0028072" izz="0.00307" ixy="-5.28e-07" ixz="3.779e-05" iyz="-2.57e-07"/>
    </inertial>
  </link>
  <joint name="joint_a1" type="revolute">
    <parent link="link_0"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.102" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967059728" upper="2.967059728" effort="176" velocity="1.919862177"/>
  </joint>
  <link name="link_1">
    <inertial>
      <origin xyz="-6.3e-08 0.023327 0.118146" rpy="0 0 0"/>
      <mass value="2.3034"/>
      <inertia ixx="0.0156081" iyy="0.0153468" izz="0.0044074" ixy="6e-08" ixz="-1.65e-07" iyz="0.00319169"/>
    </inertial>
  </link>
  <joint name="joint_a2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2085" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395102" upper="2.094395102" effort="176" velocity="1.919862177"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="1.27e-06 -0.032746 0.073656" rpy="0 0 0"/>
      <mass value="2.30344"/>
      <inertia ixx="0.0142349" iyy="0.014132" izz="0.0042479" ixy="-3.7e-08" ixz="1.71e-07" iyz="0.0022809"/>
    </inertial>
  </link>
  <joint name="joint_a3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.1915" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967059728" upper="2.967059728" effort="100" velocity="2.234021443"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="-1.41e-06 -0.02333 0.11815" rpy="0 0 0"/>
      <mass value="2.30342"/>
      <inertia ixx="0.0156098" iyy="0.0153477" izz="0.0044071" ixy="4.8e-08" ixz="1.18e-07" iyz="-0.00319216"/>
    </inertial>
  </link>
  <joint name="joint_a4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2085" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395102" upper="2.094395102" effort="100" velocity="2.234021443"/>
  </joint>
  <link name="link_4">
    <inertial>
      <origin xyz="1.1e-07 0.032744 0.073659" rpy="0 0 0"/>
      <mass value="2.30344"/>
      <inertia ixx="0.0142337" iyy="0.0141316" izz="0.0042482" ixy="-5.9e-08" ixz="-1.57e-07" iyz="-0.00228056"/>
    </inertial>
  </link>
  <joint name="joint_a5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.1915" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967059728" upper="2.967059728" effort="100" velocity="3.560471674"/>
  </joint>
  <link name="link_5">
    <inertial>
      <origin xyz="-6e-07 0.020775 0.086205" rpy="0 0 0"/>
      <mass value="1.6006"/>
      <inertia ixx="0.0088081" iyy="0.0081352" izz="0.0035971" ixy="1.23e-07" ixz="-5.7e-08" iyz="0.00261444"/>
    </inertial>
  </link>
  <joint name="joint_a6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.1985" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395102" upper="2.094395102" effort="38" velocity="3.211405824"/>
  </joint>
  <link name="link_6">
    <inertial>
      <origin xyz="-2.6e-08 -0.004518 -0.002953" rpy="0 0 0"/>
      <mass value="1.49302"/>
      <inertia ixx="0.0029854" iyy="0.0029983" izz="0.0032363" ixy="-4e-09" ixz="-1.7e-09" iyz="-2.5365e-05"/>
    </inertial>
  </link>
  <joint name="joint_a7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967059728" upper="2.967059728" effort="38" velocity="3.211405824"/>
  </joint>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 -0.015815" rpy="0 0 0"/>
      <mass value="0.10869"/>
      <inertia ixx="4.179e-05" iyy="4.179e-05" izz="7.008e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
</robot>
