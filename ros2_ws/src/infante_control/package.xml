<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>infante_control</name>
  <version>0.1.0</version>
  <description>INFANTE AUV controllers (MPC, gain-scheduled H-infinity) and guidance: pure cores and thin nodes.</description>
  <maintainer email="infante-dev@example.com">INFANTE stack developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>infante_core</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>infante_msgs</exec_depend>
  <exec_depend>infante_ros</exec_depend>
  <exec_depend>infante_sim</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-clarabel-pip</exec_depend>
  <exec_depend>python3-control-pip</exec_depend>
  <exec_depend>python3-cvxpy-pip</exec_depend>
  <exec_depend>python3-daqp-pip</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-osqp-pip</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-slycot-pip</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
