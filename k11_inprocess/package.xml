<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>k11_inprocess</name>
  <version>0.1.0</version>
  <description>K11's in-process engine (RunSpec engine 'inprocess'): the cores of the project's own nodes (simulator and controller, QED, MMAE, the oracle, the prognoser, the decision maker) stepped in one process with the sync point's block semantics, without the middleware; the same run folder and the same records, bit for bit, as the graph. k11_runner finds it at run time (nothing depends on it but the campaign: no cycle).</description>
  <maintainer email="maintainers@k11-testbed.org">K11 testbed maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>k11_core</exec_depend>
  <exec_depend>k11_conversions</exec_depend>  <!-- the parameter tables' resolution -->
  <exec_depend>k11_runner</exec_depend>  <!-- RunSpec, the graph reader, RunLog, the run folder -->
  <exec_depend>k11_sim</exec_depend>     <!-- each node's parameters and core factory -->
  <exec_depend>k11_lc</exec_depend>
  <exec_depend>k11_dx</exec_depend>
  <exec_depend>k11_px</exec_depend>
  <exec_depend>k11_dm</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
