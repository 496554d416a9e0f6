# The audio_classifier node's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_classify/classifier_node.py;
# `ros2 param describe /audio_classifier <name>` shows them on a running cell.
# Set a value here (or with run_cell.py --set audio_classifier.<name>=<value>) to change it; `checkpoint`
# is required: models/<run>/audio/checkpoint.pt (the main job and --replay set it).
audio_classifier:
  ros__parameters: {}
