"""rclpy adapter of the simulator core; the only module here that imports rclpy."""
