# One decision of an adaptive episode: what the orchestrator knew and what it did next.
#
# Recorded so that a replay can check every decision: the policy applied to these inputs must
# give this action, and the posterior recomputed from the bag's votes must equal this one.

std_msgs/Header header          # stamp: when it decided
string episode_id               # the episode
uint32 step                     # 0 before the first probe, then one per probe
uint32 n_vision                 # vision samples taken before this step
uint32 n_touch                  # touch samples taken before this step
uint32 n_audio                  # audio samples taken before this step
string[] labels                 # material labels, in the order of probabilities
float32[] probabilities         # the posterior it decided on (MaterialPosterior of these counts)
string[] modalities             # vision, touch, audio: the order of the arrays below
float32[] expected_gain_bits    # expected information gain of one more probe per modality (bits)
float64[] cost_s                # cost of one probe per modality (s)
uint32[] candidates_left        # planned candidates not yet probed per modality
float64 spent_cost_s            # cost of the probes so far (s)
float64 threshold               # stop when the top probability reaches this
uint32 max_probes               # stop after this many probes
float64 max_cost_s              # stop when no probe fits this cost budget (0: none)
string action                   # "probe" or "stop"
string modality                 # action probe: the modality probed next
uint32 candidate                # action probe: its rank in the attention plan (0 best)
string stop_reason              # action stop: "confident", "budget" or "exhausted"
