# The object currently in the cell: its identity and surface, never its material.

std_msgs/Header header   # frame_id: the object frame ("object"); the mesh is expressed in it
string object_id         # stable id within the object set, e.g. "study63_007"
string name              # human-readable name, e.g. "tall mug 7"
string category          # household category (mug, bowl, pan, ...); not the material
shape_msgs/Mesh mesh     # closed triangle surface, vertices in metres in the object frame
float64 bounding_radius_m  # radius of the smallest origin-centred sphere holding the mesh, m
