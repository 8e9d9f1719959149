<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>myrmex_kinematics</name>
  <version>0.1.0</version>
  <description>Whole-body kinematic model of the Myrmex hexapod (Bachega et al., IEEE Access 2023): leg FK/IK/Jacobians, body rates, stability margins, robot description and URDF. Pure Python and numpy.</description>
  <maintainer email="dev@myrmex.invalid">Myrmex developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- optional: compiled fast path; the package falls back to numpy without it -->
  <exec_depend>python3-numba</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
