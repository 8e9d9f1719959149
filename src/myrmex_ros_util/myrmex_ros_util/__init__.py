"""Node glue shared by every Myrmex package (the role ``nav2_util`` plays in Nav2).

- :mod:`myrmex_ros_util.spinning`: every node's ``main`` (:func:`run_node`) and its spin loop;
- :mod:`myrmex_ros_util.params`: parameter tables with descriptors and a frozen snapshot.

Only this glue imports rclpy; ``myrmex_kinematics`` below it has no ROS at all.
"""
