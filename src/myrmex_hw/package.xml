<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>myrmex_hw</name>
  <version>0.1.0</version>
  <description>Serial servo-bus bridge (Hitec HMI, Dynamixel 2.0) and IMU-board driver for Myrmex, with protocol emulators on pseudo-terminals.</description>
  <maintainer email="dev@myrmex.invalid">Myrmex developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>myrmex_kinematics</exec_depend>
  <exec_depend>myrmex_ros_util</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>dynamixel_sdk</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
