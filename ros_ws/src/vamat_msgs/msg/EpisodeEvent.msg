# Life-cycle event of an episode (one object explored with one strategy).

uint8 START=0
uint8 END=1
uint8 ABORT=2

std_msgs/Header header          # stamp: when the event happened
string episode_id               # unique id of the episode within the run
string object_id                # the explored object (ObjectInfo.object_id)
string strategy                 # "attention", "random" or "adaptive"
uint8 event                     # START, END or ABORT
uint32 n_vision                 # vision samples published so far in the episode
uint32 n_touch                  # touch samples published so far in the episode
uint32 n_audio                  # audio samples published so far in the episode
string message                  # human-readable detail, e.g. the reason of an ABORT
string stop_reason              # END: "plan" (a fixed plan, all taken), or adaptive's "confident", "budget", "exhausted"
float64 cost_s                  # END: robot time the episode's probes cost by the orchestrator's costs (s)
