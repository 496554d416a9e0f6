# A classifier's opinion on one sample.

std_msgs/Header header          # stamp: when the vote was made
string episode_id               # the episode of the sample
uint32 sample_index             # Sample.index of the classified sample
string modality                 # vision, touch or audio
string model_id                 # identifies the checkpoint that voted
string[] labels                 # material labels, in the order of probabilities
float32[] probabilities         # softmax probability per label, sums to 1
string predicted                # the most probable label
float32[] embedding             # backbone feature vector of the sample, used by feature fusion
