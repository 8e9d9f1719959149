"""Looking at Myrmex: the Foxglove WebSocket server node, the Foxglove layout, the RViz config.

``foxglove_server`` (:mod:`myrmex_viz.nodes.foxglove_server`) forwards the graph's topics,
as the raw CDR bytes with their ``ros2msg`` schemas, to Foxglove over its WebSocket
protocol (``foxglove-sdk``); :mod:`myrmex_viz.bridge` holds its ROS-free decisions.
"""
