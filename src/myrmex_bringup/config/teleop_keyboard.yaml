# Parameters of the myrmex_bringup `teleop_keyboard` node (see src/myrmex_bringup/README.md).
/**:
  ros__parameters:
    speed: 0.06        # m/s per move key (the gait's top speed)
    turn: 0.3          # rad/s per turn key
    max_speed: 0.06    # m/s, cap of the speed keys
    max_turn: 0.6      # rad/s, cap of the turn keys
    repeat_rate: 10.0  # Hz: the command is repeated (the planner stops after 0.5 s without)
