"""Walk a champion: `ros2 launch biped_sim walk.launch.py genome_file:=<champion.json>`.

Starts the sim and a brain running the genome in one namespace.  mode:=realtime
(the default here) lets you watch at the control rate with `ros2 topic echo
/biped/feet_x`; mode:=lockstep reproduces the evolution's distance exactly.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_genome = os.path.join(get_package_share_directory("neat_brain"), "champions",
                                  "walker.json")
    genome = LaunchConfiguration("genome_file")
    mode = LaunchConfiguration("mode")
    namespace = LaunchConfiguration("namespace")
    return LaunchDescription([
        DeclareLaunchArgument("genome_file", default_value=default_genome,
                              description="genome JSON the brain runs"),
        DeclareLaunchArgument("mode", default_value="realtime",
                              description="realtime (watch) or lockstep (exact replay)"),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of the pair"),
        Node(package="biped_sim", executable="sim", name="sim", namespace=namespace,
             output="screen", parameters=[{"mode": mode, "auto_reset": False}]),
        Node(package="neat_brain", executable="brain", name="brain", namespace=namespace,
             output="screen", parameters=[{"genome_file": genome}]),
    ])
