<?xml version="1.0"?>
<!--
  Mitsubishi PA-10 (PA10-7C), a 7-DOF S-R-S arm, for drake_srs.

  This file is the single source of truth for the arm: drake_srs.kinematics.PA10 is parsed
  from it (tests/test_model.py proves the numpy kinematics and Drake's MultibodyPlant agree).

  Frames. Every joint frame is aligned with the base in the zero pose (the arm straight up
  along +z). S1, S2, S3 sit at the shoulder centre, E1, E2 at the elbow, W1, W2 at the wrist
  centre; joint axes z, y, z, y, z, y, z. The `flange` frame is the tool flange, d_wf above
  the wrist centre, and equals frame 7 of the standard DH table in ../../README.md.
  Lengths (d_bs 0.317, d_se 0.450, d_ew 0.480, d_wf 0.070 m), joint ranges and torque limits
  are the PA10-7C values of shared/reference/pa10.md. Joint speed limits are assumed (no
  primary source).

  Masses are the MHI-supplied OpenHRP values. Inertias are DERIVED, not measured: each link
  is a solid cylinder of its visual size (m(3r^2+h^2)/12 across, m r^2/2 along the axis), the
  joint housings (S2, E1, W1) along their joint axis.

  Collision geometry: one capsule or sphere per link with the link radius; the camera's self
  filter and the clearance monitor use it.
-->
<robot name="pa10" xmlns:drake="http://drake.mit.edu">
  <material name="pa10_white"><color rgba="0.92 0.92 0.90 1"/></material>
  <material name="pa10_grey"><color rgba="0.35 0.37 0.40 1"/></material>
  <material name="pa10_blue"><color rgba="0.15 0.30 0.60 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.0585"/>
      <mass value="3.04"/>
      <inertia ixx="0.0096239" iyy="0.0096239" izz="0.012312" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0585"/>
      <geometry><cylinder radius="0.09" length="0.117"/></geometry>
      <material name="pa10_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.07"/>
      <geometry><capsule radius="0.09" length="0.02"/></geometry>
    </collision>
  </link>

  <link name="S1_link">
    <inertial>
      <origin xyz="0 0 -0.1"/>
      <mass value="9.78"/>
      <inertia ixx="0.048248" iyy="0.048248" izz="0.031296" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.1"/>
      <geometry><cylinder radius="0.08" length="0.2"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1"/>
      <geometry><capsule radius="0.08" length="0.08"/></geometry>
    </collision>
  </link>

  <link name="S2_link">
    <inertial>
      <mass value="8.41"/>
      <inertia ixx="0.035445" iyy="0.030381" izz="0.035445" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.085" length="0.17"/></geometry>
      <material name="pa10_blue"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.085"/></geometry>
    </collision>
  </link>

  <link name="S3_link">
    <inertial>
      <origin xyz="0 0 0.225"/>
      <mass value="3.52"/>
      <inertia ixx="0.043325" iyy="0.043325" izz="0.006336" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.225"/>
      <geometry><cylinder radius="0.06" length="0.37"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.225"/>
      <geometry><capsule radius="0.06" length="0.29"/></geometry>
    </collision>
  </link>

  <link name="E1_link">
    <inertial>
      <mass value="4.31"/>
      <inertia ixx="0.012319" iyy="0.01056" izz="0.012319" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.14"/></geometry>
      <material name="pa10_blue"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>

  <link name="E2_link">
    <inertial>
      <origin xyz="0 0 0.24"/>
      <mass value="3.45"/>
      <inertia ixx="0.049105" iyy="0.049105" izz="0.00621" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.24"/>
      <geometry><cylinder radius="0.06" length="0.40"/></geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.24"/>
      <geometry><capsule radius="0.06" length="0.32"/></geometry>
    </collision>
  </link>

  <link name="W1_link">
    <inertial>
      <mass value="1.46"/>
      <inertia ixx="0.0025763" iyy="0.0022082" izz="0.0025763" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.11"/></geometry>
      <material name="pa10_blue"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.055"/></geometry>
    </collision>
  </link>

  <link name="W2_link">
    <inertial>
      <origin xyz="0 0 0.055"/>
      <mass value="0.24"/>
      <inertia ixx="0.000114" iyy="0.000114" izz="0.000192" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.055"/>
      <geometry><cylinder radius="0.04" length="0.03"/></geometry>
      <material name="pa10_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.045"/>
      <geometry><capsule radius="0.04" length="0.02"/></geometry>
    </collision>
  </link>

  <link name="flange"/>

  <joint name="S1" type="revolute">
    <parent link="base_link"/><child link="S1_link"/>
    <origin xyz="0 0 0.317"/><axis xyz="0 0 1"/>
    <limit lower="-3.0892327760299634" upper="3.0892327760299634" velocity="1.0" effort="200"/>
  </joint>
  <joint name="S2" type="revolute">
    <parent link="S1_link"/><child link="S2_link"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.6406094968746698" upper="1.6406094968746698" velocity="1.0" effort="200"/>
  </joint>
  <joint name="S3" type="revolute">
    <parent link="S2_link"/><child link="S3_link"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.036872898470133" upper="3.036872898470133" velocity="2.0" effort="80"/>
  </joint>
  <joint name="E1" type="revolute">
    <parent link="S3_link"/><child link="E1_link"/>
    <origin xyz="0 0 0.450"/><axis xyz="0 1 0"/>
    <limit lower="-2.3911010752322315" upper="2.3911010752322315" velocity="2.0" effort="80"/>
  </joint>
  <joint name="E2" type="revolute">
    <parent link="E1_link"/><child link="E2_link"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-4.4505895925855405" upper="4.4505895925855405" velocity="6.28" effort="15"/>
  </joint>
  <joint name="W1" type="revolute">
    <parent link="E2_link"/><child link="W1_link"/>
    <origin xyz="0 0 0.480"/><axis xyz="0 1 0"/>
    <limit lower="-2.8797932657906435" upper="2.8797932657906435" velocity="6.28" effort="15"/>
  </joint>
  <joint name="W2" type="revolute">
    <parent link="W1_link"/><child link="W2_link"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-4.4505895925855405" upper="4.4505895925855405" velocity="6.28" effort="10"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <parent link="W2_link"/><child link="flange"/>
    <origin xyz="0 0 0.070"/>
  </joint>

  <transmission name="S1_trans"><type>transmission_interface/SimpleTransmission</type>
    <joint name="S1"/><actuator name="S1_motor"/></transmission>
  <transmission name="S2_trans"><type>transmission_interface/SimpleTransmission</type>
    <joint name="S2"/><actuator name="S2_motor"/></transmission>
  <transmission name="S3_trans"><type>transmission_interface/SimpleTransmission</type>
    <joint name="S3"/><actuator name="S3_motor"/></transmission>
  <transmission name="E1_trans"><type>transmission_interface/SimpleTransmission</type>
    <joint name="E1"/><actuator name="E1_motor"/></transmission>
  <transmission name="E2_trans"><type>transmission_interface/SimpleTransmission</type>
    <joint name="E2"/><actuator name="E2_motor"/></transmission>
  <transmission name="W1_trans"><type>transmission_interface/SimpleTransmission</type>
    <joint name="W1"/><actuator name="W1_motor"/></transmission>
  <transmission name="W2_trans"><type>transmission_interface/SimpleTransmission</type>
    <joint name="W2"/><actuator name="W2_motor"/></transmission>

  <!-- The arm's capsules overlap where neighbouring housings meet (S1 and S3 at the shoulder):
       self-collision is not modelled, only the arm against the world. -->
  <drake:collision_filter_group name="pa10_links">
    <drake:member link="base_link"/>
    <drake:member link="S1_link"/>
    <drake:member link="S2_link"/>
    <drake:member link="S3_link"/>
    <drake:member link="E1_link"/>
    <drake:member link="E2_link"/>
    <drake:member link="W1_link"/>
    <drake:member link="W2_link"/>
    <drake:ignored_collision_filter_group name="pa10_links"/>
  </drake:collision_filter_group>
</robot>
