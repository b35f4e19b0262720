<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>k11_px</name>
  <version>0.1.0</version>
  <description>K11 prognoser (paper 7.2): joint state-parameter estimation (UKF), unscented and Monte Carlo prediction to end of life with the k11_core batch model, a what-if interface for the decision maker, Gaussian-process regression for motor overheating, and prognostics metrics.</description>
  <maintainer email="maintainers@k11-testbed.org">K11 testbed maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>k11_core</exec_depend>
  <exec_depend>k11_msgs</exec_depend>
  <exec_depend>k11_conversions</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-filterpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
