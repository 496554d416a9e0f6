# The attention node (vamat_attention/attention_node.py): every parameter and its default.
attention:
  ros__parameters:
    camera_service: camera/capture     # CaptureView service of the exploration views
    capture_timeout_s: 10.0            # longest wait for one capture (and for the camera), s
    frame_id: object                   # frame of published points, viewpoints, markers
    exploration_views: 6               # captures of the attention strategy before planning
    exploration_elevations_deg: [25.0, -25.0]  # cycled over the exploration views, deg
    view_distance_factor: 3.0          # camera distance / bounding radius (45 deg FoV needs > 2.6)
    viewpoint_step_deg: 5.0            # Algorithm 1 grid step (azimuth and elevation), deg
    min_viewpoint_separation_deg: 30.0 # chosen viewpoints are at least this far apart, deg
    nms_window_px: 21                  # non-maximum suppression window side, px
    points_per_view: 12                # salient pixels taken per exploration view
    min_saliency_fraction: 0.05        # NMS stops below this fraction of the view's peak
    mask_erosion_px: 2                 # salient pixels this far inside the silhouette, px
    merge_distance_m: 0.004            # interest points closer than this are fused, m
    projection: perspective            # perspective | orthographic (the paper's reading)
    weights: ssim                      # ssim | equal
    ssim_iterations: 3                 # refinements of the SSIM reference map
    curvature_source: mesh             # mesh (Lee et al. on the model) | depth (depth-image curvature)
