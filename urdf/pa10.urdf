<?xml version="1.0" ?>
<!--
  Mitsubishi PA10-7C, 7 DOF (S1 S2 S3 E1 E2 W1 W2), as commonly published
  (design/formulation.md Sec. 6). Zero pose: the arm stands straight up along z.

  Distances along the stretched arm: base to shoulder (S2) 0.317 m, shoulder to
  elbow (E1) 0.450 m, elbow to wrist (W1) 0.480 m, wrist to flange 0.070 m.
  The roll joints sit in their housings along the arm, so that every link tip
  moves: S3 is s3_offset above the shoulder, E2 is e2_offset beyond the elbow.
  W2 (flange roll) sits at the flange. The tool (tool_length along the flange z
  axis) ends at the frame `tool_tip`, the hand point.

  Each link carries one collision cylinder along its axis (read as a capsule of
  the same radius and length by multipreview) and a simple visual cylinder.
-->
<robot name="pa10">
  <material name="pa10_white">
    <color rgba="0.92 0.92 0.90 1"/>
  </material>
  <material name="pa10_blue">
    <color rgba="0.20 0.35 0.75 1"/>
  </material>
  <material name="pa10_tool">
    <color rgba="0.85 0.45 0.10 1"/>
  </material>
  <link name="world"/>
  <link name="base_link">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.02"/>
      <geometry>
        <cylinder length="0.04" radius="0.12"/>
      </geometry>
      <material name="pa10_blue"/>
    </visual>
  </link>
  <joint name="base_mount" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
  </joint>
  <link name="link1">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.1585"/>
      <geometry>
        <cylinder length="0.317" radius="0.08"/>
      </geometry>
      <material name="pa10_blue"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.1585"/>
      <geometry>
        <cylinder length="0.317" radius="0.08"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.1585"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link2">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.125"/>
      <geometry>
        <cylinder length="0.25" radius="0.08"/>
      </geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.125"/>
      <geometry>
        <cylinder length="0.25" radius="0.08"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.125"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link3">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.1"/>
      <geometry>
        <cylinder length="0.2" radius="0.07"/>
      </geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.1"/>
      <geometry>
        <cylinder length="0.2" radius="0.07"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.1"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link4">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.125"/>
      <geometry>
        <cylinder length="0.25" radius="0.07"/>
      </geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.125"/>
      <geometry>
        <cylinder length="0.25" radius="0.07"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.125"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link5">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.11499999999999999"/>
      <geometry>
        <cylinder length="0.22999999999999998" radius="0.06"/>
      </geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.11499999999999999"/>
      <geometry>
        <cylinder length="0.22999999999999998" radius="0.06"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.11499999999999999"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link6">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.035"/>
      <geometry>
        <cylinder length="0.07" radius="0.06"/>
      </geometry>
      <material name="pa10_white"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.035"/>
      <geometry>
        <cylinder length="0.07" radius="0.06"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.035"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link7">
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.1"/>
      <geometry>
        <cylinder length="0.2" radius="0.025"/>
      </geometry>
      <material name="pa10_tool"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.1"/>
      <geometry>
        <cylinder length="0.2" radius="0.025"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.1"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="S1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="100" lower="-3.0892327760299634" upper="3.0892327760299634" velocity="1.0"/>
  </joint>
  <joint name="S2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin rpy="0 0 0" xyz="0 0 0.317"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" lower="-1.5882496193148399" upper="1.5882496193148399" velocity="1.0"/>
  </joint>
  <joint name="S3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin rpy="0 0 0" xyz="0 0 0.25"/>
    <axis xyz="0 0 1"/>
    <limit effort="100" lower="-3.036872898470133" upper="3.036872898470133" velocity="2.0"/>
  </joint>
  <joint name="E1" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin rpy="0 0 0" xyz="0 0 0.2"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" lower="-2.3911010752322315" upper="2.3911010752322315" velocity="2.0"/>
  </joint>
  <joint name="E2" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin rpy="0 0 0" xyz="0 0 0.25"/>
    <axis xyz="0 0 1"/>
    <limit effort="100" lower="-4.4505895925855405" upper="4.4505895925855405" velocity="6.283185307179586"/>
  </joint>
  <joint name="W1" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin rpy="0 0 0" xyz="0 0 0.22999999999999998"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" lower="-2.8797932657906435" upper="2.8797932657906435" velocity="6.283185307179586"/>
  </joint>
  <joint name="W2" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin rpy="0 0 0" xyz="0 0 0.07"/>
    <axis xyz="0 0 1"/>
    <limit effort="100" lower="-4.4505895925855405" upper="4.4505895925855405" velocity="6.283185307179586"/>
  </joint>
  <link name="flange"/>
  <joint name="flange_joint" type="fixed">
    <parent link="link7"/>
    <child link="flange"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
  </joint>
  <link name="tool_tip"/>
  <joint name="tool_tip_joint" type="fixed">
    <parent link="link7"/>
    <child link="tool_tip"/>
    <origin rpy="0 0 0" xyz="0 0 0.2"/>
  </joint>
</robot>
