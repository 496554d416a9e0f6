# The bag_player node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_cell/bag_player_node.py;
# `ros2 param describe /bag_player <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set bag_player.<name>=<value>) to change it; `bag` is
# required: run_cell.py --replay <bag> sets it.
bag_player:
  ros__parameters: {}
