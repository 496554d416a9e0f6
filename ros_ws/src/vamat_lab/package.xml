<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vamat_lab</name>
  <version>0.1.0</version>
  <description>Experiments that run on the vamat cell: the main job, the study (collection, folds, results, report, adaptive replay), object pools and sharded collection, material-free priors, the vamat-1k benchmark and run reports. No node package depends on it.</description>
  <maintainer email="maintainers@vamat.dev">vamat maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>vamat_bag</exec_depend>
  <exec_depend>vamat_cell</exec_depend>
  <exec_depend>vamat_classify</exec_depend>
  <exec_depend>vamat_common</exec_depend>
  <exec_depend>vamat_msgs</exec_depend>
  <exec_depend>vamat_sensors</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <!-- pip-only, pinned in requirements/python.txt: dask[distributed] (sharded collection) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
