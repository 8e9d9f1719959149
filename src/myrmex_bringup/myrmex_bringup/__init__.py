"""The graph description and the launcher that starts it without ros2 launch."""
