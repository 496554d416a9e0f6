# The fusion's posterior over materials after the votes of the first n samples of each modality.
#
# The normalised product of the calibrated probabilities of those samples (uniform prior), with
# each modality's expected information gain of one more probe. Keyed by the counts, not by the
# order the votes arrived in, so the adaptive orchestrator waits for the one matching its own.

std_msgs/Header header          # stamp: when it was computed
string episode_id               # the episode
uint32 n_vision                 # vision votes it holds (the first n_vision samples)
uint32 n_touch                  # touch votes it holds
uint32 n_audio                  # audio votes it holds
string[] labels                 # material labels, in the order of probabilities
float32[] probabilities         # posterior per label, sums to 1
string[] modalities             # modalities with a gain, in the order of expected_gain_bits
float32[] expected_gain_bits    # mutual information of the material and one more vote (bits)
string method                   # "calibrated_product"
string message                  # detail, e.g. that no likelihood models were loaded (every gain 0)
