# Ground truth: the material of an object. Only published on scene/ground_truth,
# which no classifier or fusion node subscribes to.

std_msgs/Header header
string object_id         # the object this label belongs to (ObjectInfo.object_id)
string material          # one of ceramic, iron, plastic, polycarbonate, steel, wood
