# Surface points chosen for touch and impact probing, with their saliency.

std_msgs/Header header              # frame_id: the object frame
string episode_id                   # the episode the plan belongs to
string strategy                     # "attention" or "random"
geometry_msgs/Point[] points        # points on the object surface, m, object frame
geometry_msgs/Vector3[] normals     # outward unit surface normals at the points, object frame
float32[] saliency                  # saliency of each point in [0, 1] (0 for random points)
