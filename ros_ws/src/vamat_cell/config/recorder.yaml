# The recorder node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_cell/recorder_node.py;
# `ros2 param describe /recorder <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set recorder.<name>=<value>) to change it, e.g.
#   compression: zstd   # about half the size, at some CPU while the cell runs.
recorder:
  ros__parameters: {}
