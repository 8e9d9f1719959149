"""rclpy adapters of the myrmex_hw cores; the only modules here that import rclpy."""
