# The cell's fused material decision for one episode.

std_msgs/Header header          # stamp: when the decision was made
string episode_id               # the decided episode
string predicted                # the fused material label
string[] labels                 # material labels, in the order of probabilities
float32[] probabilities         # fused probability per label, sums to 1
string[] modalities             # modalities that contributed, e.g. [vision, touch, audio]
string[] modality_predictions   # per-modality decision (majority vote), aligned with modalities
uint32[] samples_used           # samples used per modality, aligned with modalities (probes taken)
string method                   # fusion method, e.g. "feature_mlp", "mean_probability" or "calibrated_product"
string stop_reason              # why the episode stopped sensing (EpisodeEvent.stop_reason of its END)
float64 cost_s                  # robot time its probes cost (EpisodeEvent.cost_s of its END)
