# The recorder: every topic of the graph and every service event, into <output_dir>/<run_id>/.
recorder:
  ros__parameters:
    output_dir: bags            # one folder per run below this (relative to the working directory)
    run_id: ""                  # empty: the start time, YYYYmmdd-HHMMSS; an existing run is never overwritten
    # exclude_topics: ["^/parameter_events$"]   # regular expressions of topics not to record (default: none)
    include_hidden: false       # also hidden topics (a name part starting with '_'); service events always
    discovery_period_s: 0.5     # how often new topics are looked for, s
    queue_depth: 1000           # keep-last depth of each subscription, messages
    chunk_size: 262144          # MCAP chunk size, bytes
    compression: none           # MCAP chunk compression: none (least CPU while the cell runs), lz4 or zstd (smaller)
    flush_interval_s: 0.5       # flush to disk at least this often, s: a crash loses at most this much
