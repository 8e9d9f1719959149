# posture_controller parameters (descriptions and ranges: myrmex_control/posture_params.py).
posture_controller:
  ros__parameters:
    period: 0.075            # s, the paper's T_s; 0.005 also supported
    tick_source: timer       # timer | imu
    k_pitch: 0.25
    k_roll: 0.5
    adaptive_k_pitch: 0.75   # control_mode adaptive; k_pitch, k_roll are the paper's law
    adaptive_k_roll: 0.9
    k_height: 0.25
    gain_reference_period: 0.075
    default_height: 0.1      # m, base_link above the stance feet
    max_body_rate: 0.6       # rad/s
    max_body_speed: 0.15     # m/s
    wbk_form: exact          # paper | exact | position
    attitude_control: true
    height_control: true
    imu_timeout: 0.1
    joint_states_timeout: 0.1
    gait_timeout: 0.5
    body_pose_timeout: 0.0
    wait_for_inputs: 0.0     # s of wall time a tick may wait for its inputs (lockstep sim)
    wait_max_age: 0.01       # s; inputs this old are waited for (the sample period)
    wait_gait_max_age: 0.02  # s; planner output this old is waited for (its period)
    max_backoff: 4
    swing_correction: true   # carry attitude/height corrections into the swing targets
    control_mode: paper      # paper | adaptive (load sharing, height over the stance plane)
    load_gain: 0.005         # m/s per N, adaptive: stance-foot admittance along gravity
    load_deadband: 3.0       # N
    max_load_rate: 0.03      # m/s
    max_load_offset: 0.03    # m, per foot since its touchdown
    foot_clearance: 0.0      # m, base_link over the highest stance foot
    hip_clearance: 0.0       # m, coxa bottoms over the plane of the stance feet
    max_height: 0.14         # m, the clearances raise the height reference up to this
    max_raise_rate: 0.02     # m/s, how fast the clearances raise the height reference
    gyro_damping: 0.0        # adaptive: fraction of the gyro roll/pitch rate taken off the correction
