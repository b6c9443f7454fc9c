<?xml version="1.0"?>
<!-- A small test robot for symbolic/urdf.py (written for tests/test_urdf.py).
     It has: a massless root link 'world' and a fixed mount (base_link belongs to the base);
     a continuous joint (turret); a massless intermediate link (flange) between two fixed/moving
     joints; a revolute joint with an unaligned, non-unit axis (shoulder); a non-unit prismatic axis (slide); a fixed joint merging a massive
     link with a rotated inertial (sensor into upper_arm); a prismatic joint (slide); a joint and a
     link whose names are not C identifiers (wrist-roll, hand.1); a mimic joint (finger_b mimics
     finger_a, multiplier -2, offset 0.1); a mimic joint moving a massless leaf (indicator, dropped);
     a massless fixed leaf (tool); a package:// mesh that does not exist. -->
<robot name="small-arm">
  <link name="world"/>
  <joint name="mount" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0.1 0 0.05" rpy="0 0 0.3"/>
  </joint>
  <link name="base_link">
    <visual><geometry><mesh filename="package://nowhere/meshes/base.stl"/></geometry></visual>
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.015" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="turret" type="continuous">
    <parent link="base_link"/>
    <child link="turret_link"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit effort="20" velocity="3"/>
    <dynamics damping="0.05" friction="0.1"/>
  </joint>
  <link name="turret_link">
    <inertial>
      <origin xyz="0.01 0.02 0.1" rpy="0.1 0.2 0.3"/>
      <mass value="1.5"/>
      <inertia ixx="0.02" iyy="0.025" izz="0.012" ixy="0.001" ixz="-0.002" iyz="0.0015"/>
    </inertial>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="turret_link"/>
    <child link="flange"/>
    <origin xyz="0 0.05 0.25" rpy="0.2 -0.4 0.1"/>
  </joint>
  <link name="flange"/>
  <joint name="shoulder" type="revolute">
    <parent link="flange"/>
    <child link="upper_arm"/>
    <origin xyz="0.02 0 0.03" rpy="-0.5 0.1 0.7"/>
    <axis xyz="0 1.2 1.6"/>
    <limit lower="-2" upper="2" effort="30" velocity="2"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.0 0.01 0.15" rpy="0 0.3 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.03" iyy="0.031" izz="0.004" ixy="0" ixz="0.0005" iyz="0"/>
    </inertial>
  </link>
  <joint name="sensor_mount" type="fixed">
    <parent link="upper_arm"/>
    <child link="sensor"/>
    <origin xyz="0 0.04 0.15" rpy="1.0 0 0.5"/>
  </joint>
  <link name="sensor">
    <inertial>
      <origin xyz="0.01 0 0.02" rpy="0 0 0.4"/>
      <mass value="0.2"/>
      <inertia ixx="0.0002" iyy="0.0003" izz="0.00025" ixy="0.00001" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="upper_arm"/>
    <child link="carriage"/>
    <origin xyz="0 0 0.3" rpy="0 0.3 0"/>
    <axis xyz="2 0 0"/>
    <limit lower="0" upper="0.2" effort="100" velocity="0.5"/>
  </joint>
  <link name="carriage">
    <inertial>
      <origin xyz="0.02 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.001" iyy="0.002" izz="0.0015" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="wrist-roll" type="revolute">
    <parent link="carriage"/>
    <child link="hand.1"/>
    <origin xyz="0.05 0 0.02" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="5" velocity="2"/>
  </joint>
  <link name="hand.1">
    <inertial>
      <origin xyz="0 0 0.03"/>
      <mass value="0.3"/>
      <inertia ixx="0.0004" iyy="0.0004" izz="0.0002" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="finger_a" type="revolute">
    <parent link="hand.1"/>
    <child link="finger_a_link"/>
    <origin xyz="0.01 0 0.06"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="2" velocity="2"/>
  </joint>
  <link name="finger_a_link">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="0.05"/>
      <inertia ixx="0.00002" iyy="0.00002" izz="0.000005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="finger_b" type="revolute">
    <parent link="hand.1"/>
    <child link="finger_b_link"/>
    <origin xyz="-0.01 0 0.06" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="2" velocity="2"/>
    <mimic joint="finger_a" multiplier="-2.0" offset="0.1"/>
  </joint>
  <link name="finger_b_link">
    <inertial>
      <origin xyz="0 0.005 0.025"/>
      <mass value="0.07"/>
      <inertia ixx="0.00003" iyy="0.000025" izz="0.000008" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="hand.1"/>
    <child link="tool"/>
    <origin xyz="0 0 0.1"/>
  </joint>
  <link name="tool"/>
  <joint name="indicator" type="revolute">
    <parent link="upper_arm"/>
    <child link="indicator_link"/>
    <origin xyz="0 -0.03 0.1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="shoulder" multiplier="0.5"/>
  </joint>
  <link name="indicator_link"/>
</robot>
