# The impact_audio node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_sensors/impact_audio_node.py (ImpactAudioNodeConfig, which extends
# sensor_node.py's SimulatedSensorConfig);
# `ros2 param describe /impact_audio <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set impact_audio.<name>=<value>) to change it, e.g.
#   resolution: 32   # ObjectFolder's voxel grid.
impact_audio:
  ros__parameters: {}
