<?xml version="1.0"?>
<!--
  The planar two-link arm of Chiu, Lian & Wu (2004), Section 4: the *physical* arm.

  Point masses m1 = 2 kg at the end of link 1 and m2 = 1 kg at the end of link 2, massless links,
  l1 = 1 m, l2 = 1 m. The arm moves in the world x-z plane: paper x = world x, paper y = world z.
  Both joints turn about -y, so a positive angle turns x toward +z: the joint angles are the
  paper's q1 (link 1 from paper x) and q2 (link 2 relative to link 1), and Pinocchio's default
  gravity (0, 0, -9.81) is the paper's gravity along -y. Then

    M(q) = [θ1 + 2θ2 cos q2, θ3 + θ2 cos q2; θ3 + θ2 cos q2, θ3],
    g(q) = [θ4 g cos q1 + θ3 g cos(q1 + q2); θ3 g cos(q1 + q2)],

  with θ1 = (m1 + m2) l1² + m2 = 4, θ2 = m2 l1 = 1, θ3 = m2 = 1, θ4 = (m1 + m2) l1 = 3.
  The rotational inertias about the masses are exactly zero. No joint damping or friction: the
  paper's friction belongs to the plant, not to this model.
-->
<robot name="paper_two_link">
  <material name="grey">
    <color rgba="0.6 0.6 0.6 1.0"/>
  </material>
  <material name="orange">
    <color rgba="0.9 0.45 0.1 1.0"/>
  </material>
  <material name="blue">
    <color rgba="0.2 0.35 0.8 1.0"/>
  </material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.1"/>
      </geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="100"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="1 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.02" length="1"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="1 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.07"/>
      </geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="100"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="1 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.02" length="1"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="1 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
      <material name="blue"/>
    </visual>
  </link>

  <joint name="ee_joint" type="fixed">
    <parent link="link2"/>
    <child link="ee"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
  </joint>

  <link name="ee"/>
</robot>
