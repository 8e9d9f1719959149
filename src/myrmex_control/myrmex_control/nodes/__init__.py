"""rclpy adapters of the myrmex_control cores; the only modules here that import rclpy."""
