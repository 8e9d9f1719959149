# Myrmex on the official ROS 2 Jazzy image: rosdep installs what package.xml names, colcon
# builds the workspace. Untested on the machines the project is developed on (no Docker
# engine there); kept in step with package.xml and requirements.txt by reading.
#
#   docker build -f docker/Dockerfile -t myrmex .
#   docker compose -f docker/compose.yaml up
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    PIP_BREAK_SYSTEM_PACKAGES=1

RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-colcon-common-extensions python3-rosdep \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /myrmex
COPY src/ src/
COPY ros2_ws/colcon_defaults.yaml ros2_ws/colcon_defaults.yaml

# rosdep resolves the package.xml keys; the *-pip keys (pybullet, mcap, dynamixel-sdk) come
# from PyPI through rosdep's pip installer.
RUN apt-get update \
    && (rosdep init 2>/dev/null || true) \
    && rosdep update --rosdistro jazzy \
    && rosdep install --from-paths src --ignore-src -y --rosdistro jazzy \
    && rm -rf /var/lib/apt/lists/*

RUN source /opt/ros/jazzy/setup.bash \
    && cd ros2_ws \
    && colcon build --event-handlers console_cohesion+

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "myrmex_control", "myrmex.launch.py", "hardware:=sim"]
