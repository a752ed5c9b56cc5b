<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>flexjoint_live</name>
  <version>0.1.0</version>
  <description>Live view of a running flexjoint demo: a Foxglove WebSocket server forwarding the project's topics as raw CDR, and a 3D scene of the robot, the surface, the contact force and the desired path.</description>
  <maintainer email="flexjoint@example.com">flexjoint developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>flexjoint_msgs</exec_depend>
  <exec_depend>flexjoint_core</exec_depend>
  <exec_depend>flexjoint_ros</exec_depend>
  <exec_depend>flexjoint_bag</exec_depend>
  <exec_depend>flexjoint_analysis</exec_depend>
  <!-- foxglove-sdk has no rosdep key: it comes from pip (requirements/python.txt). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
