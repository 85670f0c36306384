<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pipe_conveyor_monitor</name>
  <version>0.1.0</version>
  <description>
    Lateral-force monitor for the vertical section of a pipe belt conveyor: strain acquisition,
    the Janssen/fractal lateral-force model, overload supervision, recording and review tools.
  </description>
  <maintainer email="maintainers@pipe-conveyor-monitor.invalid">pipe_conveyor_monitor maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-jsonschema</exec_depend>
  <!-- pymodbus (3.16: its server's SimDevice API; the distributions' python3-pymodbus is
       older), npTDMS, mcap, zstandard, zlib-ng, asyncua and rerun-sdk come from pip (requirements.txt pins
       them; the README's colcon route installs them), not rosdep -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
