"""Walk a champion: `ros2 launch biped_sim walk.launch.py genome_file:=<champion.json>`.

Starts the sim and a brain running the genome in one namespace.  The sim gets
the settings the genome was evolved under (its metadata.sim_settings: physics,
episode rules, extra sensor inputs), so the brain sees the inputs it expects.
mode:=realtime (the default here) lets you watch at the control rate with
`ros2 topic echo /biped/feet_x` (a new episode starts as soon as one ends; each
summary's late_targets counts the steps that acted before the brain's answer came);
mode:=lockstep replays the evolution's distance exactly: the sim runs one
episode at start-up (its `autostart` parameter) and each
`ros2 service call /biped/reset std_srvs/srv/Trigger` runs another
(`ros2 topic echo /biped/episode`).  Without launch, the same sim settings
are in the params file beside the shipped champion:
`ros2 run biped_sim sim --ros-args --params-file <share>/neat_brain/champions/walker.params.yaml`.
"""

import json
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from msg_config.config import flatten


def sim_settings(genome_file):
    with open(genome_file) as handle:
        settings = dict(json.load(handle).get("metadata", {}).get("sim_settings", {}))
    settings.pop("fitness", None)  # the manager's business, not the sim's
    # ROS parameters have no null and no untyped []: those keep the sim's defaults
    return {name: value for name, value in flatten(settings).items()
            if value is not None and value != []}


def nodes(context):
    genome_file = LaunchConfiguration("genome_file").perform(context)
    mode = LaunchConfiguration("mode").perform(context)
    namespace = LaunchConfiguration("namespace").perform(context)
    sim_parameters = {"mode": mode, "auto_reset": mode == "realtime", **sim_settings(genome_file)}
    return [
        Node(package="biped_sim", executable="sim", name="sim", namespace=namespace,
             output="screen", parameters=[sim_parameters]),
        Node(package="neat_brain", executable="brain", name="brain", namespace=namespace,
             output="screen", parameters=[{"genome_file": genome_file}]),
    ]


def generate_launch_description():
    default_genome = os.path.join(get_package_share_directory("neat_brain"), "champions",
                                  "walker.json")
    return LaunchDescription([
        DeclareLaunchArgument("genome_file", default_value=default_genome,
                              description="genome JSON the brain runs"),
        DeclareLaunchArgument("mode", default_value="realtime",
                              description="realtime (watch) or lockstep (exact replay)"),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of the pair"),
        OpaqueFunction(function=nodes),
    ])
