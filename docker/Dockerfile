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
        python3-pip python3-colcon-common-extensions python3-rosdep build-essential \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /myrmex
COPY requirements.txt requirements.txt
COPY src/ src/
COPY ros2_ws/colcon_defaults.yaml ros2_ws/colcon_defaults.yaml

# rosdep resolves the apt keys of package.xml. The PyPI-only dependencies are installed with
# pip at the versions pinned in requirements.txt instead of through rosdep's pip keys, so the
# image gets the versions the tests ran with. pybullet has no wheel for the image's Python
# 3.12 and compiles from source here (several minutes).
ARG PIP_ONLY="mcap mcap-ros2-support pybullet numba dynamixel-sdk ahrs rosbags"
RUN apt-get update \
    && (rosdep init 2>/dev/null || true) \
    && rosdep update --rosdistro jazzy \
    && rosdep install --from-paths src --ignore-src -y --rosdistro jazzy \
        --skip-keys "python3-mcap-pip python3-mcap-ros2-support-pip python3-pybullet-pip \
                     python3-dynamixel-sdk-pip" \
    && for name in $PIP_ONLY; do grep -i "^$name==" requirements.txt; done > /tmp/pip.txt \
    && pip3 install --no-cache-dir -r /tmp/pip.txt \
    && rm -rf /var/lib/apt/lists/*

RUN source /opt/ros/jazzy/setup.bash \
    && cd ros2_ws \
    && colcon build --event-handlers console_cohesion+

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "myrmex_control", "myrmex.launch.py", "hardware:=sim"]
