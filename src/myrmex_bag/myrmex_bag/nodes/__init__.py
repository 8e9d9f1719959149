"""The rclpy nodes of the bag toolkit: the recorder and the player."""
