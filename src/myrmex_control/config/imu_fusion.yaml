# imu_fusion parameters (descriptions and ranges: myrmex_control/fusion_params.py).
imu_fusion:
  ros__parameters:
    kp: 1.0                  # rad/s per rad
    ki: 0.3                  # gyro-bias integral gain (tilt error)
    ki_mag: 0.02             # gyro-bias integral gain (heading error)
    use_mag: true
    declination: 0.0         # rad, east positive (the sim's default field: 0; set your site's)
    mag_gain: 1.0
    accel_tau: 0.05          # s, low-pass of the specific force (world frame)
    accel_gate_low: 0.1      # | |a| - g | / g with full accelerometer weight
    accel_gate_high: 0.3     # ... and with none
    bias_limit: 0.2          # rad/s
    max_dt: 0.1              # s
    mag_timeout: 0.1         # s
    input_timeout: 0.5       # s
    orientation_stddev: 0.01 # rad, roll and pitch
    yaw_stddev: 0.05         # rad, with the magnetometer
    yaw_stddev_without_mag: 1.0
    diagnostics_period: 1.0  # s
