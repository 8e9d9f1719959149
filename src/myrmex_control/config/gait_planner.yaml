# gait_planner parameters (descriptions and ranges: myrmex_control/gait_params.py).
gait_planner:
  ros__parameters:
    gait: tripod                     # tripod | ripple | wave (switchable at runtime)
    tripod_duty_factor: 0.5          # support fraction; > 0.5 adds a double-support phase
    ripple_duty_factor: 0.6666666666666666
    wave_duty_factor: 0.8333333333333334
    cycle_time: 1.5                  # s
    stride_length: 0.1               # m, the paper's maximum
    step_height: 0.03                # m
    max_speed: 0.06                  # m/s, the paper's walking speed
    max_yaw_rate: 0.3                # rad/s
    max_accel: 0.3                   # m/s^2
    max_yaw_accel: 1.5               # rad/s^2
    cmd_timeout: 0.5                 # s
    joint_states_timeout: 0.2        # s
    settle_tolerance: 0.006          # m
    touchdown_depth: 0.0             # m, AEP below its reference height
    touchdown_reference: lift_off      # lift_off | stance_plane
    liftoff_wait: 0.1                # s, longest wait of a lift-off for the landing feet
    touchdown_tolerance: 0.0005      # m, no contact estimate: one this close above its AEP
    swing_mode: paper                # paper (predefined curve) | reactive (ends at contact)
    search_depth: 0.06               # m, a late foot searches this far below its AEP
    search_speed: 0.1                # m/s
    search_lead: 0.008               # m, search target at most this below the measured foot
    retry_lift: 0.025                # m, a blocked foot lifts this far higher and retries
    max_retries: 2
    swing_lift: 0.25                 # reactive: lift (and descent) fraction of a swing; 0: paper's curve
    max_step_height: 0.06            # m, the step height grows with the terrain up to this
    foothold_memory: 6               # footholds remembered for the step height
    reactive_wait: 0.8               # s, longest a lift-off waits for a searching leg
    liftoff_margin: 0.01             # m, reactive: CoG this far inside the loaded feet staying down
    swing_on_tracking: false         # reactive swings also from the tracking estimate
    contact_source: auto             # effort | tracking | auto (efforts where a leg has them)
    contact_touchdown_force: 1.0     # N
    contact_liftoff_force: 0.5       # N
    contact_ticks: 2                 # estimates in a row for a touchdown or a lift-off
    servo_stiffness: 100.0           # N m/rad, tracking source
    servo_no_load_speed: 7.48        # rad/s, tracking source (HSR-5990TG at 7.4 V)
    slip_distance: 0.002             # m per tick
    joint_commands_timeout: 0.5      # s
    touchdown_window: 0.005          # m, one further than this from its AEP is not waited for
    lead_time: 0.0                   # s; the posture period removes the servo lag
    knots: 9
    rate: 50.0                       # Hz
    tick_source: timer               # timer | joint_states (one tick per 1/rate of samples)
    diagnostics_period: 1.0          # s
