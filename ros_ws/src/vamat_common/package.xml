<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vamat_common</name>
  <version>0.1.0</version>
  <description>What every vamat package shares and no simulator is needed for: conversions between messages and numpy in the style of cv_bridge, pose and look-at geometry, the object-announcement readers, the bag reader, the graph's QoS profiles, node start-up and spin helpers.</description>
  <maintainer email="maintainers@vamat.dev">vamat maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>shape_msgs</exec_depend>
  <exec_depend>vamat_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-trimesh</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- pip-only, pinned in requirements/python.txt: mcap, rosbags (the bag reader) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
