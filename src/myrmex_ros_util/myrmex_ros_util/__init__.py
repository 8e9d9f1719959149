"""Node glue shared by every Myrmex package (the role ``nav2_util`` plays in Nav2).

- :mod:`myrmex_ros_util.spinning`: every node's ``main`` (:func:`run_node`) and its spin loop;
- :mod:`myrmex_ros_util.params`: parameter tables with descriptors and a frozen snapshot;
- :mod:`myrmex_ros_util.stamps`: the time rule for trusting a header stamp;
- :mod:`myrmex_ros_util.health`, :mod:`myrmex_ros_util.diagnostics`: windowed rates, levels
  and the ``/diagnostics`` reporter every control and hardware node uses.

Only this glue imports rclpy; ``myrmex_kinematics`` below it has no ROS at all.
"""
