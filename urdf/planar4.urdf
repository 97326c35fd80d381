<?xml version="1.0" ?>
<!--
  A 4-link planar arm in the x-y plane (paper Fig. 5): revolute joints J1..J4
  about z, link i of length l_i along its x axis, the hand point at the frame
  `tip`. Each link carries a collision cylinder along x (read as a capsule by
  multipreview) and the same visual cylinder.
-->
<robot name="planar4">
  <material name="planar_link">
    <color rgba="0.20 0.45 0.80 1"/>
  </material>
  <link name="world"/>
  <link name="base_link"/>
  <joint name="base_mount" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
  </joint>
  <link name="link1">
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.2 0 0"/>
      <geometry>
        <cylinder length="0.4" radius="0.03"/>
      </geometry>
      <material name="planar_link"/>
    </visual>
    <collision>
      <origin rpy="0 1.5707963267948966 0" xyz="0.2 0 0"/>
      <geometry>
        <cylinder length="0.4" radius="0.03"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.2 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link2">
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.2 0 0"/>
      <geometry>
        <cylinder length="0.4" radius="0.03"/>
      </geometry>
      <material name="planar_link"/>
    </visual>
    <collision>
      <origin rpy="0 1.5707963267948966 0" xyz="0.2 0 0"/>
      <geometry>
        <cylinder length="0.4" radius="0.03"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.2 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link3">
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.15 0 0"/>
      <geometry>
        <cylinder length="0.3" radius="0.03"/>
      </geometry>
      <material name="planar_link"/>
    </visual>
    <collision>
      <origin rpy="0 1.5707963267948966 0" xyz="0.15 0 0"/>
      <geometry>
        <cylinder length="0.3" radius="0.03"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.15 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="link4">
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.1 0 0"/>
      <geometry>
        <cylinder length="0.2" radius="0.03"/>
      </geometry>
      <material name="planar_link"/>
    </visual>
    <collision>
      <origin rpy="0 1.5707963267948966 0" xyz="0.1 0 0"/>
      <geometry>
        <cylinder length="0.2" radius="0.03"/>
      </geometry>
    </collision>
    <inertial>
      <origin rpy="0 0 0" xyz="0.1 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="J1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0"/>
  </joint>
  <joint name="J2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin rpy="0 0 0" xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0"/>
  </joint>
  <joint name="J3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin rpy="0 0 0" xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0"/>
  </joint>
  <joint name="J4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin rpy="0 0 0" xyz="0.3 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" lower="-3.141592653589793" upper="3.141592653589793" velocity="1.0"/>
  </joint>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed">
    <parent link="link4"/>
    <child link="tip"/>
    <origin rpy="0 0 0" xyz="0.2 0 0"/>
  </joint>
</robot>
