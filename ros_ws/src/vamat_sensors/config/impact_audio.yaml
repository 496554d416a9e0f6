# The simulated impact microphone (vamat_sensors impact_audio_node). Read-only at run time.
impact_audio:
  ros__parameters:
    service_introspection: metadata  # service events: metadata (the data is on the sensor topic), contents or off
    object_set: study63          # object set name or manifest path; the scene node's too
    resolution: 24               # voxels along the longest extent (ObjectFolder used 32^3)
    max_dofs: 12000              # bulky objects are voxelised coarser to stay under this many DOFs
    n_modes: 40                  # elastic modes per object; those in 20 Hz - 20 kHz are kept
    duration_s: 2.0              # s (ObjectFolder 2.0 renders 2 s)
    sample_rate_hz: 44100        # Hz
    snr_db: 40.0                 # dB, clip RMS over microphone-noise RMS
    max_force_n: 100.0           # N; strikes ask for (0, max_force_n]
    surface_tolerance_m: 0.001   # m; a struck point further from the surface is refused
    cache_dir: ""                # empty: $VAMAT_CACHE_DIR/modal or ~/.cache/vamat/modal
    analysis_wait_s: 20.0        # s a strike waits for a running modal analysis before refusing
    frame_id: microphone         # frame id of impact_audio/audio
