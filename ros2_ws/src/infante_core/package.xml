<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>infante_core</name>
  <version>0.1.0</version>
  <description>The INFANTE stack's ROS-free core: the project's errors, typed samples, frames (NED/FRD and ENU/FLU), stamp gates, physical ranges. No ROS dependency.</description>
  <maintainer email="infante-dev@example.com">INFANTE stack developers</maintainer>
  <license>Apache-2.0</license>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
