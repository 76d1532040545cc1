<?xml version="1.0"?>
<package format="3">
  <name>biped_sim</name>
  <version>0.1.0</version>
  <description>PyBullet sagittal-plane muscle skeleton and its sim node (ros2 run biped_sim sim). Installed by the biped_neat distribution.</description>
  <maintainer email="maintainers@biped-neat.invalid">biped_neat maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>biped_neat</exec_depend>
  <export><build_type>ament_python</build_type></export>
</package>
