<?xml version='1.0' encoding='UTF-8'?>
<robot name="swmr_paper">
  <link name="base">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="18000.0"/>
      <inertia ixx="15000.0" ixy="0.0" ixz="0.0" iyy="55500.0" iyz="0.0" izz="67500.0"/>
    </inertial>
    <visual name="base_visual">
      <geometry>
        <box size="6.0 3.0 1.0"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="base"/>
    </visual>
  </link>
  <link name="wheel_FR">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="100.0"/>
      <inertia ixx="7.583333333333333" ixy="0.0" ixz="0.0" iyy="12.5" iyz="0.0" izz="7.583333333333333"/>
    </inertial>
    <visual name="wheel_FR_visual">
      <geometry>
        <cylinder radius="0.5" length="0.4"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0"/>
      <material name="tire"/>
    </visual>
  </link>
  <link name="wheel_FL">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="100.0"/>
      <inertia ixx="7.583333333333333" ixy="0.0" ixz="0.0" iyy="12.5" iyz="0.0" izz="7.583333333333333"/>
    </inertial>
    <visual name="wheel_FL_visual">
      <geometry>
        <cylinder radius="0.5" length="0.4"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0"/>
      <material name="tire"/>
    </visual>
  </link>
  <link name="wheel_BR">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="100.0"/>
      <inertia ixx="7.583333333333333" ixy="0.0" ixz="0.0" iyy="12.5" iyz="0.0" izz="7.583333333333333"/>
    </inertial>
    <visual name="wheel_BR_visual">
      <geometry>
        <cylinder radius="0.5" length="0.4"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0"/>
      <material name="tire"/>
    </visual>
  </link>
  <link name="wheel_BL">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="100.0"/>
      <inertia ixx="7.583333333333333" ixy="0.0" ixz="0.0" iyy="12.5" iyz="0.0" izz="7.583333333333333"/>
    </inertial>
    <visual name="wheel_BL_visual">
      <geometry>
        <cylinder radius="0.5" length="0.4"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948963 -0.0 0.0"/>
      <material name="tire"/>
    </visual>
  </link>
  <link name="armR_mount"/>
  <link name="armR_link1">
    <inertial>
      <origin xyz="0.0 0.0 0.5" rpy="0.0 -0.0 0.0"/>
      <mass value="2000.0"/>
      <inertia ixx="211.66666666666666" ixy="0.0" ixz="0.0" iyy="211.66666666666666" iyz="0.0" izz="90.0"/>
    </inertial>
    <visual name="armR_link1_visual">
      <geometry>
        <cylinder radius="0.3" length="1.0"/>
      </geometry>
      <origin xyz="0.0 0.0 0.5" rpy="0.0 -0.0 0.0"/>
      <material name="arm"/>
    </visual>
  </link>
  <link name="armR_link2">
    <inertial>
      <origin xyz="2.6 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1830.0"/>
      <inertia ixx="36.60000000000001" ixy="0.0" ixz="0.0" iyy="4141.900000000001" iyz="0.0" izz="4141.900000000001"/>
    </inertial>
    <visual name="armR_link2_visual">
      <geometry>
        <cylinder radius="0.2" length="5.2"/>
      </geometry>
      <origin xyz="2.6 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="arm_alt"/>
    </visual>
  </link>
  <link name="armR_link3">
    <inertial>
      <origin xyz="0.9 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="688.0"/>
      <inertia ixx="4.9536" ixy="0.0" ixz="0.0" iyy="188.23680000000002" iyz="0.0" izz="188.23680000000002"/>
    </inertial>
    <visual name="armR_link3_visual">
      <geometry>
        <cylinder radius="0.12" length="1.8"/>
      </geometry>
      <origin xyz="0.9 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="arm"/>
    </visual>
  </link>
  <link name="armR_tip"/>
  <link name="armL_mount"/>
  <link name="armL_link1">
    <inertial>
      <origin xyz="0.0 0.0 0.5" rpy="0.0 -0.0 0.0"/>
      <mass value="2000.0"/>
      <inertia ixx="211.66666666666666" ixy="0.0" ixz="0.0" iyy="211.66666666666666" iyz="0.0" izz="90.0"/>
    </inertial>
    <visual name="armL_link1_visual">
      <geometry>
        <cylinder radius="0.3" length="1.0"/>
      </geometry>
      <origin xyz="0.0 0.0 0.5" rpy="0.0 -0.0 0.0"/>
      <material name="arm"/>
    </visual>
  </link>
  <link name="armL_link2">
    <inertial>
      <origin xyz="2.6 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="1830.0"/>
      <inertia ixx="36.60000000000001" ixy="0.0" ixz="0.0" iyy="4141.900000000001" iyz="0.0" izz="4141.900000000001"/>
    </inertial>
    <visual name="armL_link2_visual">
      <geometry>
        <cylinder radius="0.2" length="5.2"/>
      </geometry>
      <origin xyz="2.6 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="arm_alt"/>
    </visual>
  </link>
  <link name="armL_link3">
    <inertial>
      <origin xyz="0.9 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="688.0"/>
      <inertia ixx="4.9536" ixy="0.0" ixz="0.0" iyy="188.23680000000002" iyz="0.0" izz="188.23680000000002"/>
    </inertial>
    <visual name="armL_link3_visual">
      <geometry>
        <cylinder radius="0.12" length="1.8"/>
      </geometry>
      <origin xyz="0.9 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="arm"/>
    </visual>
  </link>
  <link name="armL_tip"/>
  <joint name="susp_FR" type="prismatic">
    <parent link="base"/>
    <child link="wheel_FR"/>
    <origin xyz="2.161103713567096 -1.7 -0.8" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-1000000.0" upper="1000000.0"/>
  </joint>
  <joint name="susp_FL" type="prismatic">
    <parent link="base"/>
    <child link="wheel_FL"/>
    <origin xyz="2.161103713567096 1.7 -0.8" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-1000000.0" upper="1000000.0"/>
  </joint>
  <joint name="susp_BR" type="prismatic">
    <parent link="base"/>
    <child link="wheel_BR"/>
    <origin xyz="-1.8388962864329044 -1.7 -0.8" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-1000000.0" upper="1000000.0"/>
  </joint>
  <joint name="susp_BL" type="prismatic">
    <parent link="base"/>
    <child link="wheel_BL"/>
    <origin xyz="-1.8388962864329044 1.7 -0.8" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-1000000.0" upper="1000000.0"/>
  </joint>
  <joint name="armR_mount_fixed" type="fixed">
    <parent link="base"/>
    <child link="armR_mount"/>
    <origin xyz="-1.5 -0.9 0.5" rpy="0.0 -0.0 0.0"/>
  </joint>
  <joint name="armR_q1" type="revolute">
    <parent link="armR_mount"/>
    <child link="armR_link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <joint name="armR_q2" type="revolute">
    <parent link="armR_link1"/>
    <child link="armR_link2"/>
    <origin xyz="0.0 0.0 1.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <joint name="armR_q3" type="revolute">
    <parent link="armR_link2"/>
    <child link="armR_link3"/>
    <origin xyz="5.2 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <joint name="armR_tip_fixed" type="fixed">
    <parent link="armR_link3"/>
    <child link="armR_tip"/>
    <origin xyz="1.8 0.0 0.0" rpy="0.0 -0.0 0.0"/>
  </joint>
  <joint name="armL_mount_fixed" type="fixed">
    <parent link="base"/>
    <child link="armL_mount"/>
    <origin xyz="-1.5 0.9 0.5" rpy="0.0 -0.0 0.0"/>
  </joint>
  <joint name="armL_q1" type="revolute">
    <parent link="armL_mount"/>
    <child link="armL_link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <joint name="armL_q2" type="revolute">
    <parent link="armL_link1"/>
    <child link="armL_link2"/>
    <origin xyz="0.0 0.0 1.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <joint name="armL_q3" type="revolute">
    <parent link="armL_link2"/>
    <child link="armL_link3"/>
    <origin xyz="5.2 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="1000000.0" velocity="1000000.0" lower="-12.566370614359172" upper="12.566370614359172"/>
  </joint>
  <joint name="armL_tip_fixed" type="fixed">
    <parent link="armL_link3"/>
    <child link="armL_tip"/>
    <origin xyz="1.8 0.0 0.0" rpy="0.0 -0.0 0.0"/>
  </joint>
  <material name="base">
    <color rgba="0.85 0.55 0.1 1.0"/>
  </material>
  <material name="tire">
    <color rgba="0.15 0.15 0.15 1.0"/>
  </material>
  <material name="arm">
    <color rgba="0.2 0.4 0.8 1.0"/>
  </material>
  <material name="arm_alt">
    <color rgba="0.6 0.75 0.95 1.0"/>
  </material>
</robot>
