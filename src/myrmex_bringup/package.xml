<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>myrmex_bringup</name>
  <version>0.1.0</version>
  <description>The whole Myrmex graph: the launcher, launch files and the paper's experiments on the simulator.</description>
  <maintainer email="dev@myrmex.invalid">Myrmex developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>myrmex_kinematics</exec_depend>
  <exec_depend>myrmex_ros_util</exec_depend>
  <exec_depend>myrmex_control</exec_depend>
  <exec_depend>myrmex_hw</exec_depend>
  <exec_depend>myrmex_sim</exec_depend>
  <exec_depend>myrmex_bag</exec_depend>
  <exec_depend>myrmex_description</exec_depend>
  <exec_depend>myrmex_viz</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
