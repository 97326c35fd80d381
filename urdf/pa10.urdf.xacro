<?xml version="1.0"?>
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
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="pa10">
  <xacro:arg name="tool_length" default="0.2"/>
  <xacro:arg name="base_xyz" default="0 0 0"/>
  <xacro:arg name="s3_offset" default="0.25"/>
  <xacro:arg name="e2_offset" default="0.25"/>

  <xacro:property name="tool_length" value="$(arg tool_length)"/>
  <xacro:property name="s3_offset" value="$(arg s3_offset)"/>
  <xacro:property name="e2_offset" value="$(arg e2_offset)"/>
  <xacro:property name="d_base_shoulder" value="0.317"/>
  <xacro:property name="d_shoulder_elbow" value="0.450"/>
  <xacro:property name="d_elbow_wrist" value="0.480"/>
  <xacro:property name="d_wrist_flange" value="0.070"/>
  <xacro:property name="deg" value="${pi / 180.0}"/>

  <material name="pa10_white"><color rgba="0.92 0.92 0.90 1"/></material>
  <material name="pa10_blue"><color rgba="0.20 0.35 0.75 1"/></material>
  <material name="pa10_tool"><color rgba="0.85 0.45 0.10 1"/></material>

  <!-- A link whose body is a cylinder of radius r and length len along its z axis. -->
  <xacro:macro name="arm_link" params="name r length material">
    <link name="${name}">
      <visual>
        <origin xyz="0 0 ${length / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${r}" length="${length}"/></geometry>
        <material name="${material}"/>
      </visual>
      <collision>
        <origin xyz="0 0 ${length / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${r}" length="${length}"/></geometry>
      </collision>
      <inertial>
        <origin xyz="0 0 ${length / 2}" rpy="0 0 0"/>
        <mass value="1.0"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
      </inertial>
    </link>
  </xacro:macro>

  <!-- A revolute joint at height z in its parent link, about axis. -->
  <xacro:macro name="arm_joint" params="name parent child z axis limit_deg velocity">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <origin xyz="0 0 ${z}" rpy="0 0 0"/>
      <axis xyz="${axis}"/>
      <limit lower="${-limit_deg * deg}" upper="${limit_deg * deg}" effort="100" velocity="${velocity}"/>
    </joint>
  </xacro:macro>

  <link name="world"/>
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.04"/></geometry>
      <material name="pa10_blue"/>
    </visual>
  </link>
  <joint name="base_mount" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="$(arg base_xyz)" rpy="0 0 0"/>
  </joint>

  <xacro:arm_link name="link1" r="0.08" length="${d_base_shoulder}" material="pa10_blue"/>
  <xacro:arm_link name="link2" r="0.08" length="${s3_offset}" material="pa10_white"/>
  <xacro:arm_link name="link3" r="0.07" length="${d_shoulder_elbow - s3_offset}" material="pa10_white"/>
  <xacro:arm_link name="link4" r="0.07" length="${e2_offset}" material="pa10_white"/>
  <xacro:arm_link name="link5" r="0.06" length="${d_elbow_wrist - e2_offset}" material="pa10_white"/>
  <xacro:arm_link name="link6" r="0.06" length="${d_wrist_flange}" material="pa10_white"/>
  <xacro:arm_link name="link7" r="0.025" length="${tool_length}" material="pa10_tool"/>

  <xacro:arm_joint name="S1" parent="base_link" child="link1" z="0" axis="0 0 1" limit_deg="177" velocity="1.0"/>
  <xacro:arm_joint name="S2" parent="link1" child="link2" z="${d_base_shoulder}" axis="0 1 0" limit_deg="91" velocity="1.0"/>
  <xacro:arm_joint name="S3" parent="link2" child="link3" z="${s3_offset}" axis="0 0 1" limit_deg="174" velocity="2.0"/>
  <xacro:arm_joint name="E1" parent="link3" child="link4" z="${d_shoulder_elbow - s3_offset}" axis="0 1 0" limit_deg="137" velocity="2.0"/>
  <xacro:arm_joint name="E2" parent="link4" child="link5" z="${e2_offset}" axis="0 0 1" limit_deg="255" velocity="${2 * pi}"/>
  <xacro:arm_joint name="W1" parent="link5" child="link6" z="${d_elbow_wrist - e2_offset}" axis="0 1 0" limit_deg="165" velocity="${2 * pi}"/>
  <xacro:arm_joint name="W2" parent="link6" child="link7" z="${d_wrist_flange}" axis="0 0 1" limit_deg="255" velocity="${2 * pi}"/>

  <link name="flange"/>
  <joint name="flange_joint" type="fixed">
    <parent link="link7"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool_tip"/>
  <joint name="tool_tip_joint" type="fixed">
    <parent link="link7"/>
    <child link="tool_tip"/>
    <origin xyz="0 0 ${tool_length}" rpy="0 0 0"/>
  </joint>
</robot>
