# The scene node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_sensors/scene_node.py (SceneNodeConfig);
# `ros2 param describe /scene <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set scene.<name>=<value>) to change it, e.g.
#   object_set: pybullet_examples.
scene:
  ros__parameters: {}
