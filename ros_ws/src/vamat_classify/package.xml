<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vamat_classify</name>
  <version>0.1.0</version>
  <description>Material classifiers of vamat: datasets from bags, torchvision models, training, evaluation, majority voting and feature fusion, and the classifier and fusion nodes.</description>
  <maintainer email="maintainers@vamat.dev">vamat maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>vamat_bag</exec_depend>
  <exec_depend>vamat_common</exec_depend>
  <exec_depend>vamat_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-torchvision</exec_depend>
  <!-- pip-only, pinned in requirements/python.txt: rosbags, mcap -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
