<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>k11_gs</name>
  <version>0.1.0</version>
  <description>K11 ground station: a node serving a web page (FastAPI, uvicorn, WebSocket) of live telemetry and the PDM loop's reasoning, with fault injection, simulator pause and deadman manual drive.</description>
  <maintainer email="maintainers@k11-testbed.org">K11 testbed maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>k11_core</exec_depend>
  <exec_depend>k11_msgs</exec_depend>
  <exec_depend>k11_conversions</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-fastapi-pip</exec_depend>
  <exec_depend>python3-uvicorn-pip</exec_depend>
  <exec_depend>python3-websockets-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-httpx-pip</test_depend>
  <test_depend>python3-playwright-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
