<?xml version="1.0"?>
<!--
  A 4-link planar arm in the x-y plane (paper Fig. 5): revolute joints J1..J4
  about z, link i of length l_i along its x axis, the hand point at the frame
  `tip`. Each link carries a collision cylinder along x (read as a capsule by
  multipreview) and the same visual cylinder.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="planar4">
  <xacro:arg name="l1" default="0.4"/>
  <xacro:arg name="l2" default="0.4"/>
  <xacro:arg name="l3" default="0.3"/>
  <xacro:arg name="l4" default="0.2"/>
  <xacro:arg name="radius" default="0.03"/>
  <xacro:arg name="base_xyz" default="0 0 0"/>
  <!-- joint limits [rad]: J1..J4 in [ji_lower, ji_upper], default [-pi, pi] -->
  <xacro:arg name="j1_lower" default="${-pi}"/>
  <xacro:arg name="j1_upper" default="${pi}"/>
  <xacro:arg name="j2_lower" default="${-pi}"/>
  <xacro:arg name="j2_upper" default="${pi}"/>
  <xacro:arg name="j3_lower" default="${-pi}"/>
  <xacro:arg name="j3_upper" default="${pi}"/>
  <xacro:arg name="j4_lower" default="${-pi}"/>
  <xacro:arg name="j4_upper" default="${pi}"/>
  <xacro:property name="radius" value="$(arg radius)"/>

  <material name="planar_link"><color rgba="0.20 0.45 0.80 1"/></material>

  <xacro:macro name="planar_link" params="name length">
    <link name="${name}">
      <visual>
        <origin xyz="${length / 2} 0 0" rpy="0 ${pi / 2} 0"/>
        <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
        <material name="planar_link"/>
      </visual>
      <collision>
        <origin xyz="${length / 2} 0 0" rpy="0 ${pi / 2} 0"/>
        <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
      </collision>
      <inertial>
        <origin xyz="${length / 2} 0 0" rpy="0 0 0"/>
        <mass value="1.0"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
      </inertial>
    </link>
  </xacro:macro>

  <xacro:macro name="planar_joint" params="name parent child x lower upper">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <origin xyz="${x} 0 0" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="${lower}" upper="${upper}" effort="10" velocity="1.0"/>
    </joint>
  </xacro:macro>

  <link name="world"/>
  <link name="base_link"/>
  <joint name="base_mount" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="$(arg base_xyz)" rpy="0 0 0"/>
  </joint>

  <xacro:planar_link name="link1" length="$(arg l1)"/>
  <xacro:planar_link name="link2" length="$(arg l2)"/>
  <xacro:planar_link name="link3" length="$(arg l3)"/>
  <xacro:planar_link name="link4" length="$(arg l4)"/>

  <xacro:planar_joint name="J1" parent="base_link" child="link1" x="0"
                      lower="$(arg j1_lower)" upper="$(arg j1_upper)"/>
  <xacro:planar_joint name="J2" parent="link1" child="link2" x="$(arg l1)"
                      lower="$(arg j2_lower)" upper="$(arg j2_upper)"/>
  <xacro:planar_joint name="J3" parent="link2" child="link3" x="$(arg l2)"
                      lower="$(arg j3_lower)" upper="$(arg j3_upper)"/>
  <xacro:planar_joint name="J4" parent="link3" child="link4" x="$(arg l3)"
                      lower="$(arg j4_lower)" upper="$(arg j4_upper)"/>

  <link name="tip"/>
  <joint name="tip_joint" type="fixed">
    <parent link="link4"/>
    <child link="tip"/>
    <origin xyz="$(arg l4) 0 0" rpy="0 0 0"/>
  </joint>
</robot>
