orchestrator:
  ros__parameters:
    # Objects to explore (ids of the scene's object set); [""] (ROS has no typed empty list): every object.
    object_ids: [""]
    # Sampling strategies, each object is explored once per strategy: attention, random.
    strategies: [attention, random]
    # Samples per object, as in the study: attention takes the top 4 viewpoints and points,
    # random 6 of each (252 and 378 samples per modality over 63 objects).
    attention_views: 4
    attention_points: 4
    random_views: 6
    random_points: 6
    run_seed: 0               # seeds every plan, capture and probe of the run
    touch_force_n: 10.0       # tactile pressing force, N
    strike_force_n: 5.0       # impact force of the striker, N
    service_timeout_s: 60.0   # per service call
    max_attempts: 8           # calls per service before the episode is aborted (back-off: 6.35 s in all)
    concurrent_sensing: true  # sense the three modalities at once (each sensor's requests in order);
                              # false: one request at a time, as one arm carrying every sensor would
    requests_in_flight: 3     # with concurrent_sensing, requests queued at each sensor (it never waits for us)
    retry_delay_s: 0.05       # first pause between attempts, doubled after each (an object not yet announced)
    wait_for_decision: true   # false when collecting training data without classifiers
    decision_timeout_s: 60.0
    recorder_node: recorder   # before the first episode, wait until this node records every topic it is to record ("": do not)
    fusion_node: fusion       # ... and, with wait_for_decision, until this node hears cell/episode and a classifier
                              # the samples of each modality it fuses (its parameter 'modalities') ("": do not)
    wait_for_subscribers_s: 10.0  # ... at most this long
    start_on_trigger: false   # true: each episode waits until orchestrator/start_episode (std_srvs/Trigger) is called
