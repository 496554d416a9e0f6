# The camera node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_sensors/camera_node.py (CameraNodeConfig, which extends
# sensor_node.py's SimulatedSensorConfig);
# `ros2 param describe /camera <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set camera.<name>=<value>) to change it, e.g.
#   width: 320.
camera:
  ros__parameters: {}
