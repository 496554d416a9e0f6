# The bag player: republishes a recorded run's episodes and samples (raw CDR, recorded QoS).
bag_player:
  ros__parameters:
    bag: ""                   # required: the bag folder bags/<run>/ (or its .mcap file)
    rate: 1.0                 # 1.0 the recorded timing, 2.0 twice as fast, 0 as fast as possible
    # Regular expressions of the recorded topics to replay (whole name, leading '/' optional).
    # Never ground truth; add "scene/object" to replay the explored objects' meshes too.
    topics: ["cell/episode", "cell/samples/.*"]
    subscriber_timeout_s: 30.0  # longest wait for the replayed topics to have min_subscribers, s
    min_subscribers: 1        # matched subscribers per cell or volatile topic before the first message
    start_delay_s: 1.0        # pause after that, s: the rest of the graph (votes -> fusion) matches meanwhile
    wait_for_decision: true   # after an episode's END, wait for its fusion/decision (deterministic replay)
    decision_timeout_s: 60.0  # longest wait for one decision, s; then the replay goes on with a warning
    queue_depth: 1000         # keep-last depth of every publisher (at least the recorded depth)
    exit_when_done: true      # exit with status 0 once every message is published
