# The touch_classifier node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_classify/classifier_node.py;
# `ros2 param describe /touch_classifier <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set touch_classifier.<name>=<value>) to change it; `checkpoint`
# is required: models/<run>/touch/checkpoint.pt (the main job and --replay set it).
touch_classifier:
  ros__parameters: {}
