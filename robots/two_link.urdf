<?xml version="1.0"?>
<!--
  The two-link planar arm of Section V of "On the Robust Adaptive Sliding Mode Control of
  Robot Manipulators": point masses m1 = m2 = 0.5 kg at the link tips, r1 = 1 m, r2 = 0.8 m,
  revolute joints in the vertical x-z plane. Both joints turn about -y, so q = 0 points the
  arm along +x (horizontal) and q > 0 raises it; gravity is -z (Pinocchio's default).
  The links themselves are massless; their visual cylinders and spheres carry no inertia.
  Friction is given in <dynamics>: viscous v_i = damping, Coulomb xi_i = friction. The values
  below are the project's choice for the paper's Examples (the paper does not state them):
  within +-A of the controller's nominal [0.5 0.5 1.0 1.0] (see robots/README.md).
-->
<robot name="two_link">
  <material name="steel"><color rgba="0.55 0.6 0.65 1"/></material>
  <material name="orange"><color rgba="0.95 0.45 0.1 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/>
    <dynamics damping="0.6" friction="1.2"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="1.0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="1.0"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="1.0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/>
    <dynamics damping="0.4" friction="0.8"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.8 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.8"/></geometry>
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0.8 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <link name="tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
  </joint>
</robot>
