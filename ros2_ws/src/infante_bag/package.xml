<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>infante_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-compatible MCAP recording (pure writer core), the recorder node, and bag recovery.</description>
  <maintainer email="infante-dev@example.com">INFANTE stack developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>infante_core</exec_depend>
  <exec_depend>infante_ros</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
