<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vamat_bag</name>
  <version>0.1.0</version>
  <description>vamat's bags, readable without rclpy: the rosbag2-compatible MCAP writer and reader, metadata.yaml, message definitions, repair of unfinished bags, merging of split files, ordering by episode, and the labelled samples a bag holds (the bag as a dataset).</description>
  <maintainer email="maintainers@vamat.dev">vamat maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>vamat_common</exec_depend>
  <exec_depend>vamat_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pip-only, pinned in requirements/python.txt: mcap, rosbags -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
