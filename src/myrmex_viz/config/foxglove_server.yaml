# foxglove_server parameters (descriptions and ranges: myrmex_viz/nodes/foxglove_server.py).
foxglove_server:
  ros__parameters:
    host: 127.0.0.1              # this machine only; see the README before changing it
    port: 8765
    topics: ['']                 # empty: every topic of the graph
    exclude: ['']
    allow_client_publish: false  # true: Foxglove clients may publish (e.g. cmd_vel)
    discovery_period: 1.0        # s
    time_period: 0.1             # s
