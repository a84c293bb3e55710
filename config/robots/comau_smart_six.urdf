<?xml version="1.0"?>
<!--
  Comau SMART SiX (6 kg payload, 1.4 m reach) for frontel, written from the
  public kinematic facts: shoulder height 0.450 m, shoulder offset 0.150 m,
  upper arm 0.590 m, elbow offset 0.130 m, forearm 0.647 m, flange 0.095 m;
  joint ranges +-170, -85..+155, -170..0, +-210, +-130, +-2700 degrees;
  speeds 140/160/170/450/375/550 degrees/s.

  Conventions (ours, not the controller's): base_link is the world frame W,
  z up. At all-zero joints the upper arm is vertical and the forearm points
  along +x; joints 2 and 3 turn about +y (positive tips the arm forward and
  down), joints 4 and 6 about the forearm/flange x axis. The Comau
  controller's own frames (z down at the base) and signs differ: map joint
  values before driving a real arm.

  Collision geometry: primitives per link (URDF has no capsule: cylinders
  and spheres), and a camera bracket fixed to the flange (link_6). The
  camera's hand-eye transform X_FC (flange to camera) is a config value
  (robot.hand_eye in config/system.yaml), not part of this file.
-->
<robot name="comau_smart_six">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 0.15" rpy="0.000000 0.000000 0.000000"/>
      <geometry><cylinder radius="0.2" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <collision>
      <origin xyz="0.05 0 0.37" rpy="0.000000 0.000000 0.000000"/>
      <geometry><box size="0.36 0.3 0.16"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <collision>
      <origin xyz="0 0 0.295" rpy="0.000000 0.000000 0.000000"/>
      <geometry><cylinder radius="0.09" length="0.59"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0.000000 0.000000 0.000000"/>
      <geometry><sphere radius="0.11"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <collision>
      <origin xyz="0 0 0" rpy="0.000000 0.000000 0.000000"/>
      <geometry><sphere radius="0.11"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.08" rpy="0.000000 0.000000 0.000000"/>
      <geometry><box size="0.22 0.2 0.24"/></geometry>
    </collision>
  </link>
  <link name="link_4">
    <collision>
      <origin xyz="0.32 0 0" rpy="0.000000 1.570796 0.000000"/>
      <geometry><cylinder radius="0.07" length="0.52"/></geometry>
    </collision>
  </link>
  <link name="link_5">
    <collision>
      <origin xyz="0 0 0" rpy="0.000000 0.000000 0.000000"/>
      <geometry><sphere radius="0.075"/></geometry>
    </collision>
  </link>
  <link name="link_6">
    <collision>
      <origin xyz="-0.015 0 0" rpy="0.000000 1.570796 0.000000"/>
      <geometry><cylinder radius="0.045" length="0.03"/></geometry>
    </collision>
  </link>
  <link name="camera_bracket">
    <collision>
      <origin xyz="0.03 0 0.05" rpy="0.000000 0.000000 0.000000"/>
      <geometry><box size="0.06 0.16 0.1"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="2.443461" effort="1000"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.15 0 0.45" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.483530" upper="2.705260" velocity="2.792527" effort="1000"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.59" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.967060" upper="0.000000" velocity="2.967060" effort="1000"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.13" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.665191" upper="3.665191" velocity="7.853982" effort="1000"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.647 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.268928" upper="2.268928" velocity="6.544985" effort="1000"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.095 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-47.123890" upper="47.123890" velocity="9.599311" effort="1000"/>
  </joint>
  <joint name="camera_bracket_joint" type="fixed">
    <parent link="link_6"/>
    <child link="camera_bracket"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
