<?xml version="1.0"?>
<!-- The 3R spatial open chain of chapter 6: joint 1 about the vertical z axis, joints 2 and 3 about
     parallel horizontal axes (y). Link lengths 0.4 m (base column), 0.5 m (upper arm), 0.4 m (forearm).
     Masses, centres of mass off the joint axes and a non-diagonal inertia (link2, rotated <inertial>) are
     realistic for a small aluminium arm; see robots/README.md. -->
<robot name="3r">
  <link name="base"/>

  <link name="link1">
    <inertial>
      <origin xyz="0.01 0.0 0.2" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.045" ixy="0.0" ixz="-0.001" iyy="0.045" iyz="0.0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="60" velocity="3"/>
    <dynamics damping="0.1" friction="0.05"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.25 0.02 0.01" rpy="0.1 -0.2 0.3"/>
      <mass value="2.0"/>
      <inertia ixx="0.004" ixy="0.0005" ixz="0.0002" iyy="0.045" iyz="0.0001" izz="0.044"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="60" velocity="3"/>
    <dynamics damping="0.1" friction="0.05"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.2 0.0 -0.015" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0015" ixy="0.0" ixz="0.0008" iyy="0.017" iyz="0.0" izz="0.0165"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="3"/>
    <dynamics damping="0.05" friction="0.02"/>
  </joint>

  <!-- a tool flange welded to the forearm tip: its mass is merged into link3 -->
  <link name="tool">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0.4 0 0" rpy="0 1.5708 0"/>
  </joint>
</robot>
