# The simulated robot in one container; a second service records a bag of every topic.
#   docker compose -f docker/compose.yaml up
services:
  sim:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: myrmex:latest
    network_mode: host
    ipc: host
    environment:
      ROS_DOMAIN_ID: "${ROS_DOMAIN_ID:-42}"
      ROS_AUTOMATIC_DISCOVERY_RANGE: "${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
    command: ["ros2", "launch", "myrmex_control", "myrmex.launch.py", "hardware:=sim",
              "scenario:=${MYRMEX_SCENARIO:-flat}"]
  record:
    image: myrmex:latest
    depends_on: [sim]
    network_mode: host
    ipc: host
    environment:
      ROS_DOMAIN_ID: "${ROS_DOMAIN_ID:-42}"
      ROS_AUTOMATIC_DISCOVERY_RANGE: "${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
    volumes:
      - ../output:/myrmex/output
    command: ["ros2", "run", "myrmex_control", "myrmex_bag", "record", "--all",
              "-o", "/myrmex/output/docker_run"]
