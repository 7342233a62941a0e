<?xml version="1.0"?>
<!--
  Seven-DOF serial test arm for neurosmc dynamics tests (Pinocchio oracle).
  Deliberately general: rotated and translated joint origins (including a tilted base),
  unaligned, negative and unit joint axes, a heavy "sensor" link on a fixed joint in the
  middle of the chain, a fixed tool link "ee_link" at the tip, and every link with an
  offset and rotated centre of mass and a full (non-diagonal) positive-definite inertia
  tensor that satisfies the triangle inequality. No <dynamics> (no friction/damping).
-->
<robot name="seven_dof_arm">
  <link name="world"/>

  <link name="base_link">
    <inertial>
      <origin xyz="0.01 -0.02 0.05" rpy="0.1 0.0 -0.2"/>
      <mass value="4.0"/>
      <inertia ixx="0.02048360" ixy="-0.00077741" ixz="0.00199088" iyy="0.02533052" iyz="-0.00119066" izz="0.02918588"/>
    </inertial>
  </link>

  <link name="link1">
    <inertial>
      <origin xyz="0.012 0.031 0.105" rpy="0.21 -0.13 0.37"/>
      <mass value="3.2"/>
      <inertia ixx="0.03000694" ixy="-0.00024132" ixz="0.00330349" iyy="0.02425770" iyz="0.00614831" izz="0.01573536"/>
    </inertial>
  </link>

  <link name="link2">
    <inertial>
      <origin xyz="-0.021 0.094 0.018" rpy="-0.32 0.18 0.11"/>
      <mass value="2.7"/>
      <inertia ixx="0.02086583" ixy="0.00527866" ixz="-0.00207598" iyy="0.01180939" iyz="0.00142503" izz="0.02132478"/>
    </inertial>
  </link>

  <link name="link3">
    <inertial>
      <origin xyz="0.035 -0.012 0.082" rpy="0.15 0.27 -0.44"/>
      <mass value="2.1"/>
      <inertia ixx="0.01112494" ixy="-0.00152468" ixz="-0.00402614" iyy="0.01650186" iyz="-0.00050281" izz="0.01137320"/>
    </inertial>
  </link>

  <link name="sensor_link">
    <inertial>
      <origin xyz="0.004 -0.007 0.021" rpy="0.05 -0.09 0.6"/>
      <mass value="6.5"/>
      <inertia ixx="0.02083455" ixy="0.00146512" ixz="-0.00133769" iyy="0.02081779" iyz="-0.00339701" izz="0.02834766"/>
    </inertial>
  </link>

  <link name="link4">
    <inertial>
      <origin xyz="-0.014 0.061 0.027" rpy="0.42 0.08 -0.19"/>
      <mass value="1.6"/>
      <inertia ixx="0.00850486" ixy="0.00122275" ixz="-0.00078343" iyy="0.00509849" iyz="0.00136831" izz="0.00739664"/>
    </inertial>
  </link>

  <link name="link5">
    <inertial>
      <origin xyz="0.022 0.009 0.071" rpy="-0.17 -0.31 0.26"/>
      <mass value="1.2"/>
      <inertia ixx="0.00586658" ixy="0.00055219" ixz="-0.00068744" iyy="0.00570366" iyz="0.00145486" izz="0.00342976"/>
    </inertial>
  </link>

  <link name="link6">
    <inertial>
      <origin xyz="0.011 -0.027 0.014" rpy="0.33 0.22 0.51"/>
      <mass value="0.8"/>
      <inertia ixx="0.00223545" ixy="0.00009682" ixz="-0.00030362" iyy="0.00191190" iyz="0.00020817" izz="0.00285265"/>
    </inertial>
  </link>

  <link name="link7">
    <inertial>
      <origin xyz="-0.006 0.013 0.031" rpy="-0.28 0.14 -0.36"/>
      <mass value="0.45"/>
      <inertia ixx="0.00083063" ixy="0.00000682" ixz="0.00013302" iyy="0.00073569" iyz="0.00008703" izz="0.00058368"/>
    </inertial>
  </link>

  <link name="ee_link">
    <inertial>
      <origin xyz="0.003 0.008 0.024" rpy="0.19 -0.23 0.41"/>
      <mass value="0.3"/>
      <inertia ixx="0.00039238" ixy="-0.00001550" ixz="-0.00000909" iyy="0.00032962" iyz="0.00004722" izz="0.00027800"/>
    </inertial>
  </link>

  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0.05 -0.03 0.12" rpy="0.04 -0.06 0.3"/>
  </joint>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="87" velocity="2.2" lower="-2.9" upper="2.9"/>
  </joint>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.02 0.04 0.21" rpy="-1.5708 0.12 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="87" velocity="2.2" lower="-1.8" upper="1.8"/>
  </joint>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.015 0.27 -0.01" rpy="1.2 -0.3 0.45"/>
    <axis xyz="0.2672612419124244 0.5345224838248488 0.8017837257372732"/>
    <limit effort="87" velocity="2.2" lower="-2.9" upper="2.9"/>
  </joint>

  <joint name="sensor_mount" type="fixed">
    <parent link="link3"/>
    <child link="sensor_link"/>
    <origin xyz="0.06 -0.02 0.19" rpy="0.35 0.25 -0.6"/>
  </joint>

  <joint name="joint4" type="revolute">
    <parent link="sensor_link"/>
    <child link="link4"/>
    <origin xyz="-0.01 0.03 0.07" rpy="-0.4 0.7 0.2"/>
    <axis xyz="-1 0 0"/>
    <limit effort="87" velocity="2.2" lower="-3.0" upper="0.1"/>
  </joint>

  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.03 0.16 0.05" rpy="0.9 0 -0.35"/>
    <axis xyz="-0.6 0 0.8"/>
    <limit effort="12" velocity="2.6" lower="-2.9" upper="2.9"/>
  </joint>

  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.01 -0.02 0.14" rpy="-0.25 -0.55 0.8"/>
    <axis xyz="0 0 -1"/>
    <limit effort="12" velocity="2.6" lower="-0.2" upper="3.8"/>
  </joint>

  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.04 -0.05 0.06" rpy="0.6 0.3 -0.15"/>
    <axis xyz="0.48 -0.6 0.64"/>
    <limit effort="12" velocity="2.6" lower="-2.9" upper="2.9"/>
  </joint>

  <joint name="tool_mount" type="fixed">
    <parent link="link7"/>
    <child link="ee_link"/>
    <origin xyz="0.012 -0.018 0.085" rpy="0.2 -0.4 0.7"/>
  </joint>

</robot>
