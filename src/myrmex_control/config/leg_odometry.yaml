# leg_odometry parameters (descriptions and ranges: myrmex_control/nodes/odometry_node.py).
leg_odometry:
  ros__parameters:
    odom_frame: odom
    base_frame: base_link
    publish_tf: true
    slip_speed: 0.2           # m/s from the force-weighted median planted foot: slipping
    touchdown_samples: 3      # planted samples in a row before a foot's step counts
    min_feet: 2               # fewest planted feet for a step (fewer: position held)
    rigid_speed: 0.05         # m/s, six feet within this of one rigid motion: yaw bias learnt
    min_contact_force: 0.0    # N on gait/foot_contacts for a foot in contact to count (0: none)
    contact_max_age: 0.05     # s
    input_wait: 0.5           # s a joint sample waits for the swing set, contacts, IMU of its stamp
    imu_max_age: 0.05         # s
    drift_per_metre: 0.03     # stated position stddev gained per metre walked
    position_stddev: 0.001    # m
    velocity_stddev: 0.01     # m/s
    heading: gyro             # gyro (integrated yaw rate) | imu (the IMU yaw)
    bias_time: 0.5            # s, yaw-rate bias learnt while standing on six feet
    heading_drift_per_metre: 0.035  # rad of stated yaw stddev per metre (gyro)
    input_timeout: 0.5        # s
    diagnostics_period: 1.0   # s
