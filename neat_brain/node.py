"""ROS 2 node `brain`: a NEAT phenotype between the foot flags and the muscles.

Thin wrapper over :class:`neat_brain.controller.BrainController`.  On every
``biped/foot_contacts`` message it performs exactly one network update and
publishes the 11 target angles on ``biped/target_angles`` with the same
lockstep tag, so the sim can match the answer to the step it asked about.

* The network state is reset whenever a new episode id appears in the tags.
* A repeated observation (the sim re-sends while it waits) is answered with
  the cached targets, never with a second network update.
* Genomes load from the parameter ``genome_file`` (a JSON path) or
  ``genome_json`` (the JSON text itself, which is how the evolution manager
  swaps genomes without restarting the node).  Setting either at run time
  validates the genome first; a broken one is refused with the reason and
  the previous genome stays in charge.
"""

from __future__ import annotations

import sys

import numpy as np
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

from biped_sim.model import load_model
from msg_config import ros as ros_contract
from msg_config.config import ConfigError
from neat_brain.brain_config import BrainConfig
from neat_brain.controller import BrainController, OutputMap
from neat_brain.genome import GenomeFormatError, genome_from_dict, load_genome, parse_json


def joint_limits(model_file: str = ""):
    """(lower, upper) of the skeleton's joints (rad), JOINT_NAMES order."""
    model = load_model(model_file or None)
    return model.joint_lower, model.joint_upper


def make_controller(genome, brain: BrainConfig, lower, upper) -> BrainController:
    output_map = OutputMap.from_genome_or_limits(genome, lower, upper, mode=brain.output_map,
                                                 margin=brain.output_margin)
    return BrainController(genome, output_map)


class BrainNode(Node):
    def __init__(self, **kwargs):
        super().__init__("brain", **kwargs)
        self.declare_parameter("genome_file", "", ParameterDescriptor(
            description="path of a genome JSON file to run; setting it at run time loads it"))
        self.declare_parameter("genome_json", "", ParameterDescriptor(
            description="a genome as JSON text (used by the evolution manager); takes precedence"))
        self.declare_parameter("model_file", "", ParameterDescriptor(
            description="skeleton model YAML for the joint limits of the output map "
                        "(empty: the packaged model); genomes that carry output_map ignore it"))
        ros_contract.declare_section(self, BrainConfig, "brain")

        self.controller = None
        self.genome_key = None
        self.current_episode = None
        self.last_answer = None  # (tag, targets message)
        self.brain_config = ros_contract.section_from_parameters(
            BrainConfig, "brain", ros_contract.section_values(self, BrainConfig, "brain"))
        self.limits = joint_limits(self.get_parameter("model_file").value)
        initial_json = self.get_parameter("genome_json").value
        initial_file = self.get_parameter("genome_file").value
        if initial_json or initial_file:
            try:
                self._install(self._load(genome_json=initial_json, genome_file=initial_file))
            except (GenomeFormatError, ConfigError, ValueError) as exc:
                self.get_logger().error(f"no genome loaded: {exc}")
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.pub_targets = ros_contract.publisher(self, "target_angles")
        ros_contract.subscription(self, "foot_contacts", self._on_inputs)

    # ------------------------------------------------------------------ genomes

    def _load(self, genome_json: str = "", genome_file: str = ""):
        if genome_json:
            return genome_from_dict(parse_json(genome_json, "genome_json"), source="genome_json")
        return load_genome(genome_file)

    def _install(self, genome) -> None:
        controller = make_controller(genome, self.brain_config, *self.limits)
        self.controller = controller
        self.genome_key = getattr(genome, "key", None)
        self.current_episode = None
        self.last_answer = None
        self.get_logger().info(f"genome {self.genome_key} loaded")

    def _on_set_parameters(self, params) -> SetParametersResult:
        values = {p.name: p.value for p in params}
        try:
            if "brain.output_map" in values or "brain.output_margin" in values:
                merged = ros_contract.section_values(self, BrainConfig, "brain")
                merged.update({k: v for k, v in values.items() if k.startswith("brain.")})
                self.brain_config = ros_contract.section_from_parameters(BrainConfig, "brain", merged)
            if values.get("genome_json") or values.get("genome_file"):
                self._install(self._load(genome_json=values.get("genome_json", ""),
                                         genome_file=values.get("genome_file", "")))
        except (GenomeFormatError, ConfigError, ValueError, OSError) as exc:
            self.get_logger().error(f"refused: {exc}; keeping genome {self.genome_key}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    # -------------------------------------------------------------------- steps

    def _on_inputs(self, msg) -> None:
        if self.controller is None:
            self.get_logger().warning("no genome loaded yet; set genome_file or genome_json",
                                      throttle_duration_sec=5.0)
            return
        tag_label = msg.layout.dim[0].label if msg.layout.dim else ""
        if self.last_answer is not None and tag_label and tag_label == self.last_answer[0]:
            self.pub_targets.publish(self.last_answer[1])  # a re-sent observation
            return
        problem = ros_contract.check_array(msg, self.controller.genome.num_inputs)
        if problem:
            self.get_logger().warning(f"ignoring malformed foot_contacts: {problem}",
                                      throttle_duration_sec=2.0)
            return
        tag = ros_contract.array_tag(msg)
        episode = tag[0] if tag else None
        if episode != self.current_episode or (tag and tag[1] == 0):
            self.controller.reset()
            self.current_episode = episode
        targets = self.controller(np.asarray(msg.data, dtype=np.float64))
        answer = ros_contract.tagged_array(targets, tag_label)
        self.last_answer = (tag_label, answer)
        self.pub_targets.publish(answer)


def main(args=None) -> int:
    return ros_contract.run_nodes(BrainNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
