<robot name="planar_4r">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.4 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="8.0"/>
      <inertia ixx="0.0064" ixy="0.0" ixz="0.0" iyy="0.42666666666666675" iyz="0.0" izz="0.42666666666666675"/>
    </inertial>
    <visual name="link1_beam">
      <geometry>
        <cylinder radius="0.04" length="0.8"/>
      </geometry>
      <origin xyz="0.4 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="colour1">
        <color rgba="0.85 0.33 0.1 1.0"/>
      </material>
    </visual>
    <visual name="link1_joint">
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="colour1">
        <color rgba="0.85 0.33 0.1 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.35 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="7.0"/>
      <inertia ixx="0.0056" ixy="0.0" ixz="0.0" iyy="0.28583333333333333" iyz="0.0" izz="0.28583333333333333"/>
    </inertial>
    <visual name="link2_beam">
      <geometry>
        <cylinder radius="0.04" length="0.7"/>
      </geometry>
      <origin xyz="0.35 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="colour2">
        <color rgba="0.0 0.45 0.74 1.0"/>
      </material>
    </visual>
    <visual name="link2_joint">
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="colour2">
        <color rgba="0.0 0.45 0.74 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="6.0"/>
      <inertia ixx="0.0048000000000000004" ixy="0.0" ixz="0.0" iyy="0.18000000000000002" iyz="0.0" izz="0.18000000000000002"/>
    </inertial>
    <visual name="link3_beam">
      <geometry>
        <cylinder radius="0.04" length="0.6"/>
      </geometry>
      <origin xyz="0.3 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="colour3">
        <color rgba="0.47 0.67 0.19 1.0"/>
      </material>
    </visual>
    <visual name="link3_joint">
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="colour3">
        <color rgba="0.47 0.67 0.19 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0.25 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="5.0"/>
      <inertia ixx="0.004" ixy="0.0" ixz="0.0" iyy="0.10416666666666667" iyz="0.0" izz="0.10416666666666667"/>
    </inertial>
    <visual name="link4_beam">
      <geometry>
        <cylinder radius="0.04" length="0.5"/>
      </geometry>
      <origin xyz="0.25 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="colour4">
        <color rgba="0.49 0.18 0.56 1.0"/>
      </material>
    </visual>
    <visual name="link4_joint">
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <material name="colour4">
        <color rgba="0.49 0.18 0.56 1.0"/>
      </material>
    </visual>
  </link>
  <link name="ee"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="500.0" velocity="20.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.8 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="500.0" velocity="20.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.7 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="500.0" velocity="20.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.6 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="500.0" velocity="20.0" lower="-6.283185307179586" upper="6.283185307179586"/>
  </joint>
  <joint name="ee_joint" type="fixed">
    <parent link="link4"/>
    <child link="ee"/>
    <origin xyz="0.5 0.0 0.0" rpy="0.0 -0.0 0.0"/>
  </joint>
</robot>
