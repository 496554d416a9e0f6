# The simulated DIGIT tactile sensor (vamat_sensors tactile_node). Read-only at run time.
tactile:
  ros__parameters:
    service_introspection: metadata  # service events: metadata (the data is on the sensor topic), contents or off
    object_set: study63            # object set name or manifest path; the scene node's too
    image_width: 120               # pixels: TACTO's DIGIT render, 120 wide x 160 high (tactile_qvga.yaml: the
    image_height: 160              # pixels   real DIGIT's 320 x 240 stream, 240 wide x 320 high)
    gel_width_m: 0.020             # gel extent along image x, m (TACTO's DIGIT gel: 20 mm x 30 mm)
    gel_height_m: 0.030            # gel extent along image y, m
    gel_stiffness_pa: 3.0e5        # Young's modulus of the silicone elastomer, Pa
    gel_thickness_m: 0.002         # elastomer thickness, m; spring rate = modulus / thickness
    max_force_n: 100.0             # N; probes ask for (0, max_force_n] (TACTO's 0-100 N)
    max_press_depth_m: 0.005       # m; the gel bottoms out here (TACTO's 5 mm)
    noise_std: 7.0                 # Gaussian pixel noise, levels of 255 (TACTO's DIGIT)
    surface_tolerance_m: 0.001     # m; a probed point further from the surface is refused
    frame_id: digit_optical_frame  # frame id of tactile/image_raw (z into the object, x right, y down)
