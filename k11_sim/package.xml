<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>k11_sim</name>
  <version>0.1.0</version>
  <description>K11 rover simulator node: the k11_core physics model on the graph, with fault injection, ground truth and /clock.</description>
  <maintainer email="maintainers@k11-testbed.org">K11 testbed maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>k11_core</exec_depend>
  <exec_depend>k11_msgs</exec_depend>
  <exec_depend>k11_conversions</exec_depend>
  <exec_depend>k11_lc</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
