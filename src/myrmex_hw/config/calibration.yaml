# Servo calibration of the Myrmex servo bus (read by myrmex_hw.calibration).
#
# For every joint: servo_angle = direction * (q - zero) + offset (rad), tick = center +
# ticks_per_rad * servo_angle. q is the joint angle of the kinematic model; zero is the
# model's servo_zero (robot description of myrmex_kinematics, joints.*.servo_zero_deg): the
# paper's zero-pose offset between the DH zero and the servo zero (Sec. III). offset is this
# robot's measured trim at that pose (rad); measure it with the procedure in
# src/myrmex_hw/README.md. The values below are the nominal assembly (no trim).
# Per-protocol scales apply to every joint; any joint may override them.

hmi:                       # Hitec HSR-5990TG: 600..2400 us, 1500 neutral, 10 units per degree
  ticks_per_rad: 572.9578  # 10 * 180 / pi
  center: 1500
  tick_min: 600
  tick_max: 2400
dynamixel:                 # X series: 4096 ticks per turn, 2048 at the middle
  ticks_per_rad: 651.8986  # 4096 / (2 pi)
  center: 2048
  tick_min: 0
  tick_max: 4095

joints:                    # servo_id: bus id (HMI 0..127, Dynamixel 0..252); direction: +1 or -1
  leg1_thigh: {servo_id: 1, offset: 0.0, direction: 1}
  leg1_femur: {servo_id: 2, offset: 0.0, direction: 1}
  leg1_tibia: {servo_id: 3, offset: 0.0, direction: 1}
  leg2_thigh: {servo_id: 4, offset: 0.0, direction: 1}
  leg2_femur: {servo_id: 5, offset: 0.0, direction: 1}
  leg2_tibia: {servo_id: 6, offset: 0.0, direction: 1}
  leg3_thigh: {servo_id: 7, offset: 0.0, direction: 1}
  leg3_femur: {servo_id: 8, offset: 0.0, direction: 1}
  leg3_tibia: {servo_id: 9, offset: 0.0, direction: 1}
  leg4_thigh: {servo_id: 10, offset: 0.0, direction: 1}
  leg4_femur: {servo_id: 11, offset: 0.0, direction: 1}
  leg4_tibia: {servo_id: 12, offset: 0.0, direction: 1}
  leg5_thigh: {servo_id: 13, offset: 0.0, direction: 1}
  leg5_femur: {servo_id: 14, offset: 0.0, direction: 1}
  leg5_tibia: {servo_id: 15, offset: 0.0, direction: 1}
  leg6_thigh: {servo_id: 16, offset: 0.0, direction: 1}
  leg6_femur: {servo_id: 17, offset: 0.0, direction: 1}
  leg6_tibia: {servo_id: 18, offset: 0.0, direction: 1}
