<?xml version="1.0"?>
<!--
  The three-link rotary arm of Jung (IJCAS), eq. (1) and Section 6.1.
  Joint 1 yaws about the vertical z axis; joints 2 and 3 pitch. q2 is measured upward from the
  horizontal (axis -y, so positive q2 raises the arm) and q3 relative to link 2.
  Link 1: vertical column, 0.66 m, 30 kg, a solid cylinder of radius 0.1 m on the z axis.
  Links 2 and 3: massless rods of 0.43 m carrying point masses of 17.4 kg and 4.8 kg at their
  far ends (the other reading of the paper), with no rotational inertia of their own.
-->
<robot name="jung_three_link_point_masses">
  <link name="world"/>

  <joint name="joint1" type="revolute">
    <parent link="world"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" velocity="100" lower="-6.2832" upper="6.2832"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.33" rpy="0 0 0"/>
      <mass value="30.0"/>
      <!-- solid cylinder r = 0.1, h = 0.66: Izz = m r^2/2, Ixx = Iyy = m (3 r^2 + h^2)/12 -->
      <inertia ixx="1.164" ixy="0" ixz="0" iyy="1.164" iyz="0" izz="0.15"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.66" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1000" velocity="100" lower="-6.2832" upper="6.2832"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.43 0 0" rpy="0 0 0"/>
      <mass value="17.4"/>
      <!-- point mass at the far end of the link -->
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.43 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1000" velocity="100" lower="-6.2832" upper="6.2832"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.43 0 0" rpy="0 0 0"/>
      <mass value="4.8"/>
      <!-- point mass at the far end of the link -->
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="tool" type="fixed">
    <parent link="link3"/>
    <child link="ee_link"/>
    <origin xyz="0.43 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ee_link"/>
</robot>
