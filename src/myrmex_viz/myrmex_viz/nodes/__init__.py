"""rclpy nodes of myrmex_viz."""
