# state_publisher parameters (descriptions and ranges: myrmex_description/nodes/state_publisher.py).
state_publisher:
  ros__parameters:
    frame_prefix: ''         # put before every frame id, e.g. 'robot1/'
    diagnostics_period: 1.0  # s
    input_timeout: 0.5       # s of the node clock before joint_states count as stale
