# Parameters of imu_driver (myrmex_hw); see src/myrmex_hw/README.md.
/**:
  ros__parameters:
    port: /dev/ttyUSB1
    baudrate: 115200
    frame_id: imu_link
