<?xml version="1.0"?>
<package format="3">
  <name>biped_sim</name>
  <version>0.1.0</version>
  <description>PyBullet sagittal-plane muscle skeleton and its sim node (ros2 run biped_sim sim). Installed by the biped_neat distribution.</description>
  <maintainer email="maintainers@biped-neat.invalid">biped_neat maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>biped_neat</exec_depend>
  <exec_depend>msg_config</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- launch/walk.launch.py (share/biped_sim/launch) starts neat_brain's brain -->
  <exec_depend>neat_brain</exec_depend>
  <export><build_type>ament_python</build_type></export>
</package>
