# Replay for evaluation: `python3 scripts/run_cell.py --replay bags/<run>` starts this cell with
# bag_player.bag set to that bag. No simulator runs: the bag player republishes the recorded
# episode events and samples (raw, as recorded), the classifiers vote, fusion decides, and the
# recorder writes the replay's own bag, from which the decisions are reported against the
# replayed bag's ground truth. The player's exit (all published) ends the run.
# The classifiers need their checkpoints, as in the live cell, e.g.
#   --set vision_classifier.checkpoint=models/<run>/vision/checkpoint.pt (and touch, audio,
#   fusion.fusion_checkpoint); with the live run's checkpoints the decisions are the live ones.
cell:
  namespace: /
  run_dir: runs
  bag_dir: bags
  startup_timeout_s: 120      # the classifiers load their models at start
  sigint_timeout_s: 10
  sigterm_timeout_s: 5
  nodes:
    - name: recorder          # records the replayed samples, the new votes and decisions
      package: vamat_cell
      executable: recorder
      parameters: [vamat_cell/recorder.yaml]
      overrides: {output_dir: "${bag_dir}", run_id: "${run_id}"}

    - name: vision_classifier
      package: vamat_classify
      executable: vision_classifier
      parameters: [vamat_classify/vision_classifier.yaml]
      wait_for_topics: [classify/vision/votes]

    - name: touch_classifier
      package: vamat_classify
      executable: touch_classifier
      parameters: [vamat_classify/touch_classifier.yaml]
      wait_for_topics: [classify/touch/votes]

    - name: audio_classifier
      package: vamat_classify
      executable: audio_classifier
      parameters: [vamat_classify/audio_classifier.yaml]
      wait_for_topics: [classify/audio/votes]

    - name: fusion
      package: vamat_classify
      executable: fusion
      parameters: [vamat_classify/fusion.yaml]
      wait_for_topics: [fusion/decision]

    - name: bag_player        # replays as fast as possible, one episode after the other's decision
      package: vamat_cell
      executable: bag_player
      parameters: [vamat_cell/bag_player.yaml]
      # The replayed events and samples wait for two matched subscribers each: the recorder and
      # the fusion node or the sample's classifier (the classifiers may take a while to load
      # their models). Both are latched too, so a subscriber whose side matches late still gets them.
      overrides: {rate: 0.0, wait_for_decision: true, min_subscribers: 2, subscriber_timeout_s: 120.0,
                  start_delay_s: 2.0}
      exit_stops_cell: true
      serve: false
