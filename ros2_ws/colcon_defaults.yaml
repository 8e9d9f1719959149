# colcon reads this file when run from ros2_ws/: the packages live in ../src.
build:
  base-paths: ["../src"]
  symlink-install: true
test:
  base-paths: ["../src"]
list:
  base-paths: ["../src"]
