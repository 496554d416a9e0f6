<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vamat_cell</name>
  <version>0.1.0</version>
  <description>The vamat cell as a whole: launcher, orchestrator of episodes, MCAP recorder and bag player.</description>
  <maintainer email="maintainers@vamat.dev">vamat maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>shape_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>service_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>vamat_msgs</exec_depend>
  <!-- the main job trains and reports with these; the nodes themselves do not import them -->
  <exec_depend>vamat_sensors</exec_depend>
  <exec_depend>vamat_classify</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
