<?xml version="1.0"?>
<!-- examples/my_exo: a small lower-limb exoskeleton + its 1.65 m wearer, as a CAD exporter might
     write it (docs/own-exoskeleton.md). Each link's inertial is exoskeleton + wearer segment,
     lumped; inertias of solid cylinders about the COM. Segment lengths and masses differ from
     exowalk's built-in model (thigh 0.40 m, shank 0.41 m, hips 0.18 m apart, 43.5 kg in all).
     The file's own joint names and axis conventions: the hip flexion joints turn about +y
     (+ = extension) and the right hip abduction joint about +x (+ = adduction), the other way
     round from exowalk's; my_exo.toml maps the names and gives those joints the sign -1. -->
<robot name="my_exo">
  <link name="world"/>
  <link name="pelvis">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="7.5"/>
      <inertia ixx="0.0293" ixy="0" ixz="0" iyy="0.0653" iyz="0" izz="0.0765"/>
    </inertial>
    <visual>
      <geometry><box size="0.18 0.30 0.12"/></geometry>
    </visual>
  </link>
  <joint name="pelvis_to_world" type="fixed">
    <parent link="world"/>
    <child link="pelvis"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
  </joint>

  <!-- left leg -->
  <link name="left_hip_bracket">
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.0006" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <link name="left_thigh">
    <inertial>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <mass value="11.0"/>
      <inertia ixx="0.1535" ixy="0" ixz="0" iyy="0.1535" iyz="0" izz="0.01375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.20" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.40"/></geometry>
    </visual>
  </link>
  <link name="left_shank">
    <inertial>
      <origin xyz="0.01 0 -0.23" rpy="0 0 0"/>
      <mass value="6.2"/>
      <inertia ixx="0.0907" ixy="0" ixz="0" iyy="0.0907" iyz="0" izz="0.0078"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.205" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.41"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.05 0 -0.4475" rpy="0 0 0"/>
      <geometry><box size="0.25 0.11 0.075"/></geometry>
    </visual>
  </link>
  <joint name="left_hip_abduction" type="revolute">
    <parent link="pelvis"/>
    <child link="left_hip_bracket"/>
    <origin xyz="0 0.09 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3229" upper="0.2793" effort="60" velocity="3.3"/>
    <dynamics damping="1.2" friction="0.4"/>
  </joint>
  <joint name="left_hip_flexion" type="revolute">
    <parent link="left_hip_bracket"/>
    <child link="left_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7279" upper="0.3665" effort="60" velocity="3.3"/>
    <dynamics damping="1.2" friction="0.4"/>
  </joint>
  <joint name="left_knee" type="revolute">
    <parent link="left_thigh"/>
    <child link="left_shank"/>
    <origin xyz="0 0 -0.40" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.0873" upper="1.9548" effort="60" velocity="3.3"/>
    <dynamics damping="1.2" friction="0.4"/>
  </joint>

  <!-- right leg -->
  <link name="right_hip_bracket">
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.0006" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <link name="right_thigh">
    <inertial>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <mass value="11.0"/>
      <inertia ixx="0.1535" ixy="0" ixz="0" iyy="0.1535" iyz="0" izz="0.01375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.20" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.40"/></geometry>
    </visual>
  </link>
  <link name="right_shank">
    <inertial>
      <origin xyz="0.01 0 -0.23" rpy="0 0 0"/>
      <mass value="6.2"/>
      <inertia ixx="0.0907" ixy="0" ixz="0" iyy="0.0907" iyz="0" izz="0.0078"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.205" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.41"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.05 0 -0.4475" rpy="0 0 0"/>
      <geometry><box size="0.25 0.11 0.075"/></geometry>
    </visual>
  </link>
  <joint name="right_hip_abduction" type="revolute">
    <parent link="pelvis"/>
    <child link="right_hip_bracket"/>
    <origin xyz="0 -0.09 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.2793" upper="0.3229" effort="60" velocity="3.3"/>
    <dynamics damping="1.2" friction="0.4"/>
  </joint>
  <joint name="right_hip_flexion" type="revolute">
    <parent link="right_hip_bracket"/>
    <child link="right_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7279" upper="0.3665" effort="60" velocity="3.3"/>
    <dynamics damping="1.2" friction="0.4"/>
  </joint>
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh"/>
    <child link="right_shank"/>
    <origin xyz="0 0 -0.40" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.0873" upper="1.9548" effort="60" velocity="3.3"/>
    <dynamics damping="1.2" friction="0.4"/>
  </joint>
</robot>
