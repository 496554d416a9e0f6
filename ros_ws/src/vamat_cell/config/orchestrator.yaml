# The orchestrator's settings in the default cell. Every parameter, its default and its meaning
# is declared once, in vamat_cell/core/orchestrator_config.py (OrchestratorConfig): the study's
# sample counts (attention 4 views and points, random 6), forces, time-outs and retries;
# `ros2 param describe /orchestrator <name>` shows them on a running cell. Set a value here (or
# with run_cell.py --set orchestrator.<name>=<value>) to change it, e.g.
#   object_ids: [study63_000, study63_001]   # explore only these objects (default: all)
#   concurrent_sensing: false                # one request at a time, as one arm would
#   strategies: [attention, random, adaptive]   # also probe adaptively (docs/adaptive.md)
#   adaptive_threshold: 0.99                 # stop later: when the fusion is 99 % sure
#   adaptive_max_cost_s: 20.0                # at most 20 s of probing (cost_vision_s 1, touch 4, audio 3)
orchestrator:
  ros__parameters: {}
