<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>k11_campaign</name>
  <version>0.1.0</version>
  <description>K11 validation campaigns (ROS-free core): the campaign file, the seeded scenario generator over the fault catalogue, the result store (DuckDB, one table per box, resumable), the per-run box scores from a run folder and the statistics (bootstrap intervals, paired comparisons, false alarms per hour); runs go through k11_runner.run.</description>
  <maintainer email="maintainers@k11-testbed.org">K11 testbed maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>k11_core</exec_depend>
  <exec_depend>k11_runner</exec_depend>  <!-- run(RunSpec) and RunFolder, the one loader -->
  <exec_depend>k11_inprocess</exec_depend>  <!-- engine 'inprocess' (run() finds it) -->
  <exec_depend>k11_dx</exec_depend>      <!-- the DXC metrics (scorecard.metrics) -->
  <exec_depend>k11_px</exec_depend>      <!-- the prognostics metrics -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-duckdb-pip</exec_depend>
  <exec_depend>python3-ray-pip</exec_depend>       <!-- RayExecutor -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
