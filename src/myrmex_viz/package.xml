<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>myrmex_viz</name>
  <version>0.1.0</version>
  <description>Foxglove WebSocket server node, Foxglove layout and RViz config of Myrmex.</description>
  <maintainer email="dev@myrmex.invalid">Myrmex developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>myrmex_ros_util</exec_depend>
  <!-- foxglove-sdk has no rosdep key: the pip step installs it (docs/ros2-install.md) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
