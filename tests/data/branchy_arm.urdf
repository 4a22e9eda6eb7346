<?xml version="1.0"?>
<!-- Synthetic test arm for tests/test_denoc/test_urdf.py: one 4-dof chain world -> tcp (continuous,
     revolute, prismatic on a tilted axis, revolute) with every kind of thing to merge:
     a fixed world -> base offset, a fixed "cover" link between j1 and j2, inertial origins
     with rpy, a movable side branch on the base, a movable antenna in the middle of the chain,
     a camera on a fixed joint, two fingers (the right one a mimic joint), a massless tcp.
     Leaves: side_arm, antenna, camera, tcp, finger_l, finger_r. -->
<robot name="branchy_arm">
  <link name="world"/>

  <link name="base">
    <inertial>
      <origin xyz="0.01 -0.02 0.05" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.1 0.2 0.3"/>
  </joint>

  <link name="side_arm">
    <inertial>
      <origin xyz="0.1 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="side_joint" type="revolute">
    <parent link="base"/>
    <child link="side_arm"/>
    <origin xyz="0 0.1 0.05"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>

  <link name="l1">
    <inertial>
      <origin xyz="0.02 0.01 0.15" rpy="0.3 -0.2 0.5"/>
      <mass value="3.0"/>
      <inertia ixx="0.05" ixy="0.001" ixz="-0.002" iyy="0.04" iyz="0.003" izz="0.02"/>
    </inertial>
  </link>
  <joint name="j1" type="continuous">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0.4" rpy="0.3 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.5" friction="0.1"/>
  </joint>

  <link name="l1_cover">
    <inertial>
      <origin xyz="0.03 -0.01 0.02" rpy="-0.4 0.6 0.1"/>
      <mass value="0.5"/>
      <inertia ixx="0.003" ixy="0.0002" ixz="0" iyy="0.002" iyz="-0.0001" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="cover_joint" type="fixed">
    <parent link="l1"/>
    <child link="l1_cover"/>
    <origin xyz="0.05 0 0.2" rpy="0.2 -0.4 0.7"/>
  </joint>

  <link name="l2">
    <inertial>
      <origin xyz="0.15 0.01 -0.02" rpy="0 0.1 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.06" iyz="0" izz="0.06"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1_cover"/>
    <child link="l2"/>
    <origin xyz="0 0.1 0.3" rpy="0.1 0.2 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="2"/>
    <dynamics damping="0.25"/>
  </joint>

  <link name="antenna">
    <inertial>
      <origin xyz="0.04 0.02 0.1" rpy="0.2 0.1 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0007" ixy="0" ixz="0" iyy="0.0007" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="antenna_joint" type="revolute">
    <parent link="l2"/>
    <child link="antenna"/>
    <origin xyz="0.1 0 0.05"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>

  <link name="l3">
    <inertial>
      <origin xyz="0.05 0 0.01" rpy="0.1 0.2 0.3"/>
      <mass value="1.5"/>
      <inertia ixx="0.004" ixy="0.0001" ixz="0" iyy="0.01" iyz="0" izz="0.011"/>
    </inertial>
  </link>
  <joint name="j3" type="prismatic">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0.2 0 0" rpy="0.5 0.3 -0.2"/>
    <axis xyz="0.6 0 0.8"/>
    <limit lower="-0.2" upper="0.2" effort="100" velocity="0.5"/>
    <dynamics damping="2.0"/>
  </joint>

  <link name="camera">
    <inertial>
      <origin xyz="0 0 0.01"/>
      <mass value="0.1"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00003"/>
    </inertial>
  </link>
  <joint name="camera_joint" type="fixed">
    <parent link="l3"/>
    <child link="camera"/>
    <origin xyz="0 0.04 0.03" rpy="0 -0.5 0"/>
  </joint>

  <link name="hand">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0.4"/>
      <mass value="0.6"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0009"/>
    </inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="l3"/>
    <child link="hand"/>
    <origin xyz="0.1 0 0.02" rpy="0 1.2 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="3"/>
  </joint>

  <link name="tcp"/>
  <joint name="tcp_joint" type="fixed">
    <parent link="hand"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.12" rpy="0.3 0 -0.6"/>
  </joint>

  <link name="finger_l">
    <inertial>
      <origin xyz="0 0.01 0.02"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000005"/>
    </inertial>
  </link>
  <joint name="finger_left" type="prismatic">
    <parent link="hand"/>
    <child link="finger_l"/>
    <origin xyz="0 0 0.06"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>

  <link name="finger_r">
    <inertial>
      <origin xyz="0 -0.01 0.02"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000005"/>
    </inertial>
  </link>
  <joint name="finger_right" type="prismatic">
    <parent link="hand"/>
    <child link="finger_r"/>
    <origin xyz="0 0 0.06"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
    <mimic joint="finger_left" multiplier="1" offset="0"/>
  </joint>
</robot>
