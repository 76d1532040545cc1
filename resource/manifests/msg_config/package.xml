<?xml version="1.0"?>
<package format="3">
  <name>msg_config</name>
  <version>0.1.0</version>
  <description>Topics, message types, QoS and joint order of the biped node graph. Installed by the biped_neat distribution.</description>
  <maintainer email="maintainers@biped-neat.invalid">biped_neat maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>biped_neat</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <export><build_type>ament_python</build_type></export>
</package>
