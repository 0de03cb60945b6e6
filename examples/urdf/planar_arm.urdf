<?xml version="1.0"?>
<!-- A small planar arm for `amca scenario` with from-urdf (docs/urdf.md): a shoulder and an
     elbow about parallel axes (y of the base, so the arm moves in the vertical x-z plane),
     centres of mass off the link axes, a wrist that the import locks, and a tool frame at
     the tip. Every number is made up; real arms: example-robot-data's URDFs. -->
<robot name="planar_arm">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.12 0.01 0.015"/>
      <mass value="1.2"/>
      <inertia ixx="0.0004" ixy="0" ixz="0.00005" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <link name="forearm">
    <inertial>
      <origin xyz="0.1 0.005 -0.01"/>
      <mass value="0.7"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/>
    </inertial>
  </link>
  <link name="hand">
    <inertial>
      <origin xyz="0.03 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="2.5" effort="20" velocity="4"/>
    <dynamics damping="0.4" friction="0.05"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.1" upper="2.8" effort="10" velocity="5"/>
    <dynamics damping="0.2"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.5" upper="1.5" effort="5" velocity="6"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="hand"/>
    <child link="tool"/>
    <origin xyz="0.06 0 0"/>
  </joint>
</robot>
