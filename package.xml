<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>biped_neat</name>
  <version>0.1.0</version>
  <description>
    Neuroevolved, muscle-driven 2D biped locomotion as a ROS 2 node graph
    (Topchyan and Topchyan, CSIT 2013). One ament_python distribution that
    provides the ROS packages biped_sim (PyBullet sim node), neat_brain (NEAT
    phenotype node), evolution_manager (evolution node, `evolve`) and
    msg_config (topics, types, QoS, joint order).
  </description>
  <maintainer email="maintainers@biped-neat.invalid">biped_neat maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every third-party import of the installed code (test_packaging checks it;
       resource/manifests/<pkg>/package.xml list each package's own share). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <!-- rosdep installs this key with pip (`pip install pybullet`) -->
  <exec_depend>python3-pybullet-pip</exec_depend>
  <!-- and this one too (`pip install rosbags`): deploy writes its rosbag2 files with it -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
