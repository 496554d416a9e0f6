# The simulated RGB-D camera (vamat_sensors camera_node). Read-only at run time.
camera:
  ros__parameters:
    service_introspection: metadata  # service events: metadata (the data is on the sensor topic), contents or off
    object_set: study63            # object set name or manifest path; the scene node's too
    width: 256                     # pixels (ObjectFolder rendered 256x256; the study crops 224)
    height: 256                    # pixels
    vertical_fov_deg: 45.0         # degrees
    near_m: 0.01                   # near clipping distance, m
    far_m: 10.0                    # far clipping distance, m; depth is +inf beyond / on background
    color_frame_id: camera_color_optical_frame
    depth_frame_id: camera_depth_optical_frame
