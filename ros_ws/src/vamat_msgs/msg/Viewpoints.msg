# Camera poses chosen for visual sampling.

std_msgs/Header header              # frame_id: the object frame
string episode_id                   # the episode the plan belongs to
string strategy                     # "attention" or "random"
geometry_msgs/Pose[] poses          # camera optical frame (z forward, x right, y down) in the object frame, m
float32[] scores                    # interest points visible from each pose (0 for random poses)
