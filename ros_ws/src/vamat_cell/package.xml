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
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>vamat_bag</exec_depend>
  <exec_depend>vamat_common</exec_depend>
  <exec_depend>vamat_msgs</exec_depend>
  <exec_depend>vamat_classify</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip-only, pinned in requirements/python.txt: rosbags, mcap, dask[distributed] -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
