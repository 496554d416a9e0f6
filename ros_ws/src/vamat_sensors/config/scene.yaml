# The scene (vamat_sensors scene_node): which object set the cell works on. Read-only at run time.
scene:
  ros__parameters:
    object_set: study63      # packaged set name (study63, pybullet_examples) or a manifest path
    frame_id: object         # frame of the object and its mesh
    initial_object: ""       # object id to load at start-up; empty: wait for scene/load_object
    use_mesh_cache: true     # cache generated meshes under $VAMAT_CACHE_DIR or ~/.cache/vamat
