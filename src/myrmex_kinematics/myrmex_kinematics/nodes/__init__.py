"""ROS plumbing shared by every package's nodes (rclpy is imported only where it is used)."""
