# The attention node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_attention/core/planner.py (PlannerConfig) and attention_node.py
# (AttentionNodeConfig);
# `ros2 param describe /attention <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set attention.<name>=<value>) to change it, e.g.
#   projection: orthographic   # the paper's reading of pixel-to-surface rays
attention:
  ros__parameters: {}
