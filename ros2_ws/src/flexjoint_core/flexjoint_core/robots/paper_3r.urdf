<?xml version="1.0"?>
<!--
  3R spatial arm of section 4 of "Inverse dynamics control of constrained robots in the presence of
  joint flexibility" (link side only; joint flexibility and rotors are in paper_3r_flexibility.yaml).

  World frame: y is vertical (gravity -y, set by the flexibility YAML). Joint 1 turns about the world
  y axis at the origin O; link 1 is the vertical rod OB = 0.25 m. Joint 2 at B turns about z of link 1,
  with theta_2 measured from the horizontal (positive lifts the arm). Link 2 is BC = 1 m and link 3 is
  CA = 1 m, each along its own x axis; joint 3 at C turns about z. The end point A is the frame
  `end_effector`. End point: x1 = r cos(theta1), x2 = 0.25 + sin(theta2) + sin(theta2 + theta3),
  x3 = -r sin(theta1), r = cos(theta2) + cos(theta2 + theta3).

  Links are uniform thin rods (inertia m L^2 / 12 about axes through the centre perpendicular to the
  rod, 0 about the rod axis). The motor masses are point masses at the joints they drive, carried by the
  preceding link and merged into its inertial (parallel axis theorem):
    link1: rod 18 kg, L = 0.25 m along y  + motor 2, 0.4 kg at B (0, 0.25, 0)
           mass 18.4 kg, COM y = (18 * 0.125 + 0.4 * 0.25) / 18.4 = 0.127717391304348 m
           Ixx = Izz = 18 * 0.25^2 / 12 + 18 (0.125 - c)^2 + 0.4 (0.25 - c)^2 = 0.0998641304347826
    link2: rod 8.6 kg, L = 1 m along x    + motor 3, 0.2 kg at C (1, 0, 0)
           mass 8.8 kg, COM x = (8.6 * 0.5 + 0.2 * 1) / 8.8 = 0.511363636363636 m
           Iyy = Izz = 8.6 / 12 + 8.6 (0.5 - c)^2 + 0.2 (1 - c)^2 = 0.765530303030303
    link3: rod 4.3 kg, L = 1 m along x, COM x = 0.5 m, Iyy = Izz = 4.3 / 12 = 0.358333333333333
  Inertias are about the COM, in the link frame. The motor of joint 1 sits on the fixed base.
-->
<robot name="paper_3r">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265358979" upper="3.14159265358979" effort="1000" velocity="10"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0.127717391304348 0" rpy="0 0 0"/>
      <mass value="18.4"/>
      <inertia ixx="0.0998641304347826" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.0998641304347826"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.25 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265358979" upper="3.14159265358979" effort="1000" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.511363636363636 0 0" rpy="0 0 0"/>
      <mass value="8.8"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.765530303030303" iyz="0" izz="0.765530303030303"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265358979" upper="3.14159265358979" effort="1000" velocity="10"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="4.3"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.358333333333333" iyz="0" izz="0.358333333333333"/>
    </inertial>
  </link>

  <joint name="end_effector_joint" type="fixed">
    <parent link="link3"/>
    <child link="end_effector"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
  </joint>

  <link name="end_effector"/>
</robot>
