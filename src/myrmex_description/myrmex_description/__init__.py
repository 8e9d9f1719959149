"""The robot description of Myrmex on ROS topics (``robot_description``)."""
