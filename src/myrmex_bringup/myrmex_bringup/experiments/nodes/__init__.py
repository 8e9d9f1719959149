"""rclpy side of the experiments: the driver node that publishes references and records."""
