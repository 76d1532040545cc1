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

from msg_config import ros as ros_contract


def main(args=None) -> int:
    from biped_sim.node import SimNode
    from neat_brain.node import BrainNode
    return ros_contract.run_nodes(SimNode, BrainNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
