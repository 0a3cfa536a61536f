# Parameters of bearing_monitor for --params-file (ros2 run tdirb_ros bearing_monitor
# --ros-args --params-file config/tdirb_params.yaml). Units: SI (s, Pa), arcs in degrees.
/**:
  ros__parameters:
    bearing_config: ''            # '' = the shipped paper preset (tdirb_ros/data/paper_tdirb.yaml)
    model_overrides: ['']         # e.g. ['friction_coefficient=0.15', 'slices=40']
    tilt_source: auto             # auto | misalignment | wrench
    sync_tolerance: 0.025         # s, pairing window (half a 20 Hz period)
    misalignment_timeout: 0.5     # s, older misalignment is stale (WARN)
    max_pairing_wait: 0.1         # s, longest a wrench waits for its misalignment
    input_timeout: 2.0            # s, no wrench for this long -> STALE
    non_contact_warn_deg: 225.0   # deg, WARN above this non-contact arc
    pressure_warn_pa: 1.5e+9      # Pa, WARN (our choice; set the supplier's limit)
    pressure_error_pa: 4.0e+9     # Pa, ERROR (ISO 76 static limit, roller bearings)
    max_solve_time: 0.05          # s per message
    max_solve_evaluations: 0.0    # work per message, whole-bearing evaluations (0 = none)
    max_iterations: 60
    max_backlog: 32               # wrenches solved in order after falling behind (1 = newest only)
    level_hold_s: 2.0             # s, leaving WARN/ERROR waits this long of the lower level
    diagnostics_period: 1.0       # s, /diagnostics at most this often (0 = every wrench)
    speed_source: parameter       # parameter | topic (shaft/speed, TwistStamped, rad/s)
    shaft_speed_rpm: 12.1         # rpm, the paper's rated speed
    speed_timeout: 5.0            # s, older speed: no damage counted, life WARN
    s0_warn: 2.0                  # WARN below this static safety (placeholder, owner to confirm)
    damage_warn: 0.5              # WARN above this cumulative damage
    max_gap_s: 60.0               # s, longer gaps between valid states are unmonitored
    gap_policy: skip              # skip | hold
    min_speed: 0.01               # rad/s, below: no revolutions
    life_publish_period: 60.0     # s, life status, life/summary and state file
    damage_state_file: ''         # JSON damage state ('' = none)
    initial_damage: 0.0           # fraction of L10, without a state file
    initial_revolutions: 0.0      # without a state file
    reset_damage: false           # start anew despite a refused state file (kept aside)
    frame_id: ''                  # expected input frame ('' = any)
    hardware_id: ''                # '' = the node's namespace
    marker_frame: bearing
    marker_rate: 5.0              # Hz
    publish_slice_loads: false
