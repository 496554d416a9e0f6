# The cell with a real RGB-D camera (a RealSense-style driver plus an adapter) instead of the
# simulated one: `python3 scripts/run_cell.py --config <share>/vamat_cell/config/cell_realsense.yaml`.
# The camera is `external: true`: the launcher starts nothing for it and the cell is up only
# once the driver serves camera/capture and publishes the camera topics below (names relative
# to the cell's namespace). Start the driver yourself in the same ROS domain (run_cell.py
# --domain-id N, or its ROS_DOMAIN_ID). What an adapter must provide:
#   srv camera/capture (vamat_msgs/srv/CaptureView): move the camera's optical frame
#       (z forward, x right, y down) to request.camera_pose, given in the object frame in
#       metres (a real arm moves there), take one aligned colour/depth pair and answer
#       success=true with color (sensor_msgs/Image rgb8), depth (32FC1, metres along the
#       optical axis, +inf where nothing is measured; a RealSense's 16UC1 millimetres must be
#       converted and aligned to colour), camera_info (pinhole intrinsics of both) and pose
#       (the pose actually reached, frame_id "object"); an unreachable pose or a failed grab
#       answers success=false with the reason, never a crash.
#   pub camera/color/image_raw, camera/color/camera_info, camera/depth/image_rect_raw
#       (frame_id camera_color_optical_frame) and camera/pose (geometry_msgs/PoseStamped):
#       every capture, as the simulated camera publishes them (a driver streaming more is fine).
#   sub scene/object (vamat_msgs/ObjectInfo, reliable, transient local): the object in the cell.
# realsense2_camera (camera_namespace:=/ camera_name:=camera) already publishes
# /camera/color/image_raw and /camera/color/camera_info; the adapter serves camera/capture
# and republishes aligned depth (/camera/aligned_depth_to_color/image_raw) as 32FC1 metres on
# camera/depth/image_rect_raw. Touch and audio go external the same way: replace their
# package/executable by `external: true` and wait for tactile/probe (vamat_msgs/srv/TactileProbe,
# pub tactile/image_raw rgb8) and impact_audio/probe (vamat_msgs/srv/ImpactProbe, pub
# impact_audio/audio vamat_msgs/AudioClip).
cell:
  namespace: /
  run_dir: runs
  bag_dir: bags
  startup_timeout_s: 120      # the classifiers load their models; the driver may start after the launcher
  sigint_timeout_s: 10
  sigterm_timeout_s: 5
  nodes:
    - name: recorder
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

    - name: camera            # the real camera: started by you, only waited for
      external: true
      wait_for_services: [camera/capture]
      wait_for_topics: [camera/color/image_raw, camera/color/camera_info, camera/depth/image_rect_raw]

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
      wait_for_topics: [classify/vision/votes]

    - name: touch_classifier
      package: vamat_classify
      executable: touch_classifier
      respawn: true
      parameters: [vamat_classify/touch_classifier.yaml]
      wait_for_topics: [classify/touch/votes]

    - name: audio_classifier
      package: vamat_classify
      executable: audio_classifier
      respawn: true
      parameters: [vamat_classify/audio_classifier.yaml]
      wait_for_topics: [classify/audio/votes]

    - name: fusion
      package: vamat_classify
      executable: fusion
      respawn: true
      parameters: [vamat_classify/fusion.yaml]
      wait_for_topics: [fusion/decision]

    - name: orchestrator
      package: vamat_cell
      executable: orchestrator
      parameters: [vamat_cell/orchestrator.yaml]
      exit_stops_cell: true
      serve: false
