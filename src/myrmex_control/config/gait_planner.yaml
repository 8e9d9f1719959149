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
    liftoff_load: 1.0                # N, a landing foot carrying this is down (efforts)
    touchdown_tolerance: 0.0005      # m, without efforts: one this close above its AEP
    touchdown_window: 0.005          # m, one further than this from its AEP is not waited for
    lead_time: 0.0                   # s; the posture period removes the servo lag
    knots: 9
    rate: 50.0                       # Hz
    tick_source: timer               # timer | joint_states (one tick per 1/rate of samples)
    diagnostics_period: 1.0          # s
