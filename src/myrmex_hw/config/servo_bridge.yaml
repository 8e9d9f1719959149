# Parameters of servo_bridge (myrmex_hw). Every parameter is documented in
# src/myrmex_hw/README.md and in its descriptor (ros2 param describe).
/**:
  ros__parameters:
    protocol: hmi            # hmi | dynamixel | mock
    port: /dev/ttyUSB0
    baudrate: 0              # 0 = protocol default (HMI 19200 8N2, Dynamixel 1000000 8N1)
    hmi_read_mode: set_position_reply
    cycle_rate: 0.0          # Hz; 0 = back to back (HMI ~13.8 Hz)
    command_timeout: 0.5
    watchdog_action: hold
    autostart: true
