<?xml version="1.0"?>
<!-- A small right arm with Robonaut 2's joint layout (shoulder roll, pitch,
     yaw; elbow; wrist roll, pitch, yaw), human proportions and primitive
     visuals. Frames follow ROS (REP 103): x forward, y left, z up. At zero
     posture the arm hangs straight down; negative shoulder roll raises it to
     the side, negative shoulder pitch forwards, negative elbow flexes the
     forearm forwards. The wrist roll turns the forearm about its own axis,
     at the elbow, as R2's right/j4 does. See README.md. -->
<robot name="mini_arm">
  <material name="torso_grey"><color rgba="0.55 0.55 0.6 1"/></material>
  <material name="arm_white"><color rgba="0.9 0.9 0.88 1"/></material>
  <material name="joint_gold"><color rgba="0.88 0.49 0.01 1"/></material>

  <link name="torso">
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><box size="0.2 0.3 0.5"/></geometry>
      <material name="torso_grey"/>
    </visual>
  </link>

  <link name="right_shoulder_roll_link">
    <visual>
      <geometry><sphere radius="0.055"/></geometry>
      <material name="joint_gold"/>
    </visual>
  </link>
  <link name="right_shoulder_pitch_link"/>
  <link name="right_upper_arm">
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3"/></geometry>
      <material name="arm_white"/>
    </visual>
  </link>
  <link name="right_elbow_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.04" length="0.09"/></geometry>
      <material name="joint_gold"/>
    </visual>
  </link>
  <link name="right_forearm">
    <visual>
      <origin xyz="0 0 -0.135" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.27"/></geometry>
      <material name="arm_white"/>
    </visual>
  </link>
  <link name="right_wrist_link">
    <visual>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="joint_gold"/>
    </visual>
  </link>
  <link name="right_hand">
    <visual>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry><box size="0.03 0.08 0.16"/></geometry>
      <material name="arm_white"/>
    </visual>
  </link>
  <link name="right_fingertips"/>

  <joint name="right/shoulder_roll" type="revolute">
    <parent link="torso"/>
    <child link="right_shoulder_roll_link"/>
    <origin xyz="0 -0.2 0.45" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="0.35" effort="50" velocity="2"/>
  </joint>
  <joint name="right/shoulder_pitch" type="revolute">
    <parent link="right_shoulder_roll_link"/>
    <child link="right_shoulder_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.9" upper="0.9" effort="50" velocity="2"/>
  </joint>
  <joint name="right/shoulder_yaw" type="revolute">
    <parent link="right_shoulder_pitch_link"/>
    <child link="right_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6" upper="1.6" effort="50" velocity="2"/>
  </joint>
  <joint name="right/elbow" type="revolute">
    <parent link="right_upper_arm"/>
    <child link="right_elbow_link"/>
    <origin xyz="0 0 -0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0" effort="30" velocity="2"/>
  </joint>
  <joint name="right/wrist_roll" type="revolute">
    <parent link="right_elbow_link"/>
    <child link="right_forearm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6" upper="1.6" effort="10" velocity="3"/>
  </joint>
  <joint name="right/wrist_pitch" type="revolute">
    <parent link="right_forearm"/>
    <child link="right_wrist_link"/>
    <origin xyz="0 0 -0.27" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="10" velocity="3"/>
  </joint>
  <joint name="right/wrist_yaw" type="revolute">
    <parent link="right_wrist_link"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="10" velocity="3"/>
  </joint>
  <joint name="right/fingertips" type="fixed">
    <parent link="right_hand"/>
    <child link="right_fingertips"/>
    <origin xyz="0 0 -0.16" rpy="0 0 0"/>
  </joint>
</robot>
