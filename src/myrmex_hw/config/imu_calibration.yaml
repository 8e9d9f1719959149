# Calibration of the ATmega328 IMU board (ADXL345 + ITG-3200 + HMC5883L), read by
# myrmex_hw.imu_calibration. SI value = scale * (counts * lsb) - bias, per axis, then
# rotated into imu_link by `axes` (sensor axes -> imu_link, rows are imu_link x, y, z).
# Biases are measured with the still-start procedure in src/myrmex_hw/README.md.
axes: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
accel:
  lsb: 0.0382459      # m/s^2 per count: 3.9 mg/LSB (ADXL345 full resolution) * 9.80665
  scale: [1.0, 1.0, 1.0]
  bias: [0.0, 0.0, 0.0]             # m/s^2
  variance: [4.0e-4, 4.0e-4, 8.9e-4]  # (m/s^2)^2: (290/430 ug/sqrt(Hz) * sqrt(50 Hz) * g)^2
gyro:
  lsb: 0.00121414     # rad/s per count: 1 / 14.375 deg/s
  scale: [1.0, 1.0, 1.0]
  bias: [0.0, 0.0, 0.0]             # rad/s
  variance: [4.4e-5, 4.4e-5, 4.4e-5]  # (rad/s)^2: (0.38 deg/s rms)^2
mag:
  lsb: 9.1743e-8      # tesla per count: 1 / 1090 LSB/G, 1 G = 1e-4 T
  hard_iron: [0.0, 0.0, 0.0]        # T, subtracted before soft iron
  soft_iron: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
  variance: [4.0e-14, 4.0e-14, 4.0e-14]  # T^2: (2 mG)^2
