#!/usr/bin/env bash
# Source ROS and the Myrmex workspace, then run the command.
set -e
source /opt/ros/jazzy/setup.bash
source /myrmex/ros2_ws/install/setup.bash
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
exec "$@"
