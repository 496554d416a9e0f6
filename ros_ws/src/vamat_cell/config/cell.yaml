# The default vamat cell: what `python3 scripts/run_cell.py` starts (vamat_cell.core.cell_config
# documents every key). Nodes start in this order, each as its own process; the cell is up
# when every `wait_for_services` / `wait_for_topics` name exists; the orchestrator then runs
# the episodes and its exit ends the run with its exit code. `--serve` leaves it out.
# Parameter files "<package>/<file>" are that package's installed config/<file>; a plain
# relative path is relative to this file. Overrides may use ${run_id}, ${run_dir}, ${bag_dir}.
# To drive a real sensor, replace a node's package/executable by `external: true`: the
# launcher then only waits for the services that node must serve.
# Every node but the orchestrator has `respawn: true`: after a crash it is restarted (at most
# `max_respawns`, 3, times), a request it lost is sent again, and the recorder goes on in a new
# file of the same bag; an episode that cannot complete is aborted and the run goes on.
cell:
  namespace: /
  run_dir: runs               # logs: runs/<run_id>/logs/<node>.log (relative to the working directory)
  bag_dir: bags               # the recording: bags/<run_id>/
  startup_timeout_s: 120      # the classifiers load their models at start
  sigint_timeout_s: 10        # on stop: SIGINT, then SIGTERM after this, ...
  sigterm_timeout_s: 5        # ... then SIGKILL after this
  nodes:
    - name: recorder          # first, so that it sees every topic and service of the run
      package: vamat_cell
      executable: recorder
      respawn: true
      parameters: [vamat_cell/recorder.yaml]
      overrides: {output_dir: "${bag_dir}", run_id: "${run_id}"}

    - name: scene
      package: vamat_sensors
      executable: scene
      respawn: true
      parameters: [vamat_sensors/scene.yaml]
      wait_for_services: [scene/list_objects, scene/load_object]

    - name: camera
      package: vamat_sensors
      executable: camera
      respawn: true
      parameters: [vamat_sensors/camera.yaml]
      wait_for_services: [camera/capture]

    - name: tactile
      package: vamat_sensors
      executable: tactile
      respawn: true
      parameters: [vamat_sensors/tactile.yaml]
      wait_for_services: [tactile/probe]

    - name: impact_audio
      package: vamat_sensors
      executable: impact_audio
      respawn: true
      parameters: [vamat_sensors/impact_audio.yaml]
      wait_for_services: [impact_audio/probe]

    - name: attention
      package: vamat_attention
      executable: attention
      respawn: true
      parameters: [vamat_attention/attention.yaml]
      wait_for_services: [attention/plan]

    - name: vision_classifier
      package: vamat_classify
      executable: vision_classifier
      respawn: true
      parameters: [vamat_classify/vision_classifier.yaml]
      wait_for_topics: [classify/vision/votes]   # its model is loaded

    - name: touch_classifier
      package: vamat_classify
      executable: touch_classifier
      respawn: true
      parameters: [vamat_classify/touch_classifier.yaml]
      wait_for_topics: [classify/touch/votes]   # its model is loaded

    - name: audio_classifier
      package: vamat_classify
      executable: audio_classifier
      respawn: true
      parameters: [vamat_classify/audio_classifier.yaml]
      wait_for_topics: [classify/audio/votes]   # its model is loaded

    - name: fusion
      package: vamat_classify
      executable: fusion
      respawn: true
      parameters: [vamat_classify/fusion.yaml]
      wait_for_topics: [fusion/decision]

    - name: orchestrator      # runs the episodes; its exit ends the run with its exit code
      package: vamat_cell
      executable: orchestrator
      parameters: [vamat_cell/orchestrator.yaml]
      exit_stops_cell: true
      serve: false
