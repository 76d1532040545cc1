"""One worker pair in one process: the sim node and the brain node, composed.

The same two ROS nodes as `ros2 run biped_sim sim` and `ros2 run neat_brain
brain` (same names, namespace, topics, services and parameters; `ros2 topic
echo` sees the same graph), sharing one process and one executor, the way a ROS
component container composes nodes.  A lockstep exchange then needs no
process wake-up between sim and brain, which is most of the cost of a step
through the graph on a small machine.  `evolve` starts its workers like this;
`--separate-processes` starts each node in its own process instead.
"""

from __future__ import annotations

import sys

import rclpy
import rclpy.executors
from rclpy.executors import SingleThreadedExecutor


def main(args=None) -> int:
    from biped_sim.node import SimNode
    from neat_brain.node import BrainNode
    rclpy.init(args=args if args is not None else sys.argv)
    nodes = []
    executor = SingleThreadedExecutor()
    try:
        nodes = [SimNode(), BrainNode()]
        for node in nodes:
            executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
