<?xml version="1.0"?>
<!-- The paper's two-link manipulator (Section VI) as a URDF: point masses m1 = 1 kg and m2 = 2 kg
     at the ends of links of lengths d1 = 1.5 m and d2 = 1 m (no rotational inertia), both joints
     about the base y axis, so the arm moves in the x-z plane. At q = 0 the arm hangs straight down
     (angles from the downward vertical, as in the paper); gravity acts along -z of the base frame.
     With elgen's `gravity = 9.8` this gives exactly the paper's M, C and g (tests check it against
     specs/agents/two_link.toml and against Pinocchio). -->
<robot name="two_link_planar">
  <link name="base"/>

  <joint name="q1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="5" effort="100"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 -1.5" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -1.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="5" effort="100"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 -1.0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
