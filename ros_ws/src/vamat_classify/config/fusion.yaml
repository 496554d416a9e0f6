# The fusion node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_classify/fusion_node.py;
# `ros2 param describe /fusion <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set fusion.<name>=<value>) to change it; without
# `fusion_checkpoint` (models/<run>/fusion/checkpoint.pt) it averages the votes.
fusion:
  ros__parameters: {}
