# The tactile node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_sensors/tactile_node.py (TactileNodeConfig, which extends
# sensor_node.py's SimulatedSensorConfig);
# `ros2 param describe /tactile <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set tactile.<name>=<value>) to change it; tactile_qvga.yaml
# sets the real DIGIT's QVGA stream.
tactile:
  ros__parameters: {}
