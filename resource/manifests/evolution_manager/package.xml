<?xml version="1.0"?>
<package format="3">
  <name>evolution_manager</name>
  <version>0.1.0</version>
  <description>NEAT evolution of biped walkers through the node graph (ros2 run evolution_manager evolve). Installed by the biped_neat distribution.</description>
  <maintainer email="maintainers@biped-neat.invalid">biped_neat maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>biped_neat</exec_depend>
  <exec_depend>msg_config</exec_depend>
  <exec_depend>biped_sim</exec_depend>
  <exec_depend>neat_brain</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <export><build_type>ament_python</build_type></export>
</package>
