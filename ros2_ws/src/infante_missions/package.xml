<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>infante_missions</name>
  <version>0.1.0</version>
  <description>INFANTE missions: scenarios, the stack runner, closed-loop runs on the pure core, metrics, the comparison report, Monte Carlo campaigns on dask.distributed with Parquet results. Uses everything, used by nothing.</description>
  <maintainer email="infante-dev@example.com">INFANTE stack developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>infante_bag</exec_depend>
  <exec_depend>infante_control</exec_depend>
  <exec_depend>infante_core</exec_depend>
  <exec_depend>infante_nav</exec_depend>
  <exec_depend>infante_ros</exec_depend>
  <exec_depend>infante_sim</exec_depend>
  <exec_depend>python3-dask-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-plotly</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
