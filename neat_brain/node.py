"""ROS 2 node `brain`: a NEAT phenotype between the foot flags and the muscles.

Thin wrapper over :class:`neat_brain.controller.BrainController`.  On every
``biped/foot_contacts`` message it performs exactly one network update and
publishes the 11 target angles on ``biped/target_angles`` with the same
lockstep tag, so the sim can match the answer to the step it asked about.

* The network state is reset whenever a new episode id appears in the tags
  (``lockstep:<episode>:<step>``, or ``realtime:<episode>:<step>`` from a
  realtime sim, whose every step has a label of its own).
* Observations of the wrong length (a sim started without the settings the
  genome was evolved with, e.g. without its extra inputs) are ignored, and
  said once per genome, as an error naming the inputs the genome needs and how
  to start the sim with its settings (``<genome>.params.yaml`` beside a
  champion file).
* A repeated observation (the sim re-sends while it waits) is answered with
  the cached targets, never with a second network update.
* Genomes load from the parameter ``genome_file`` (a JSON path) or
  ``genome_json`` (the JSON text itself, which is how the evolution manager
  swaps genomes without restarting the node).  A genome must carry its
  ``output_map`` (the evolution manager attaches it to every genome it hands
  out); one without is refused.  Setting either parameter at run time is
  validated first, with no effect on the node (the on-set callback), and the
  genome is installed only once the set has succeeded (the post-set
  callback); a broken genome is refused with the reason and the previous
  genome stays in charge.  Setting the genome it already runs (the same
  ``genome_json``) changes nothing, so a manager may re-send a load.
* With a secret (the manager's, for a spawned worker, or ``secret_file``;
  :mod:`msg_config.auth`) only observations with a valid MAC are taken, and
  only in order: step 0 of an episode newer than any seen from that sim, then
  each next step (a repeat is answered from the cache), so recorded messages
  replayed cannot poison the network's state; answers carry a MAC; genome
  changes are taken only from the manager that holds the secret.  Without
  one, everything is as above and unauthenticated.
* Messages not taken are counted per reason (``no_genome``, ``rejected_mac``,
  ``wrong_length``, ``malformed``, ``out_of_order``) and reported as one log
  line and a status message at most every ``report_period_s``: never one log
  call per message.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

from msg_config import auth
from msg_config import ros as ros_contract
from msg_config.interface import REALTIME_TAG_PREFIX
from neat_brain.controller import BrainController
from neat_brain.genome import GenomeFormatError, genome_from_dict, load_genome, parse_json

# MissingOutputMap is a ValueError; OSError covers a file that vanishes while read.
LOAD_ERRORS = (GenomeFormatError, ValueError, OSError)


def load_controller(genome_json: str = "", genome_file: str = "") -> BrainController:
    """Build the controller of a genome given as JSON text (preferred) or as a file path."""
    if genome_json:
        genome = genome_from_dict(parse_json(genome_json, "genome_json"), source="genome_json")
        return BrainController.from_genome(genome, source="genome_json")
    return BrainController.from_genome(load_genome(genome_file), source=genome_file)


def params_file_for(genome_file: str) -> str:
    """Return the sim params file shipped beside a champion: walker.json -> walker.params.yaml."""
    path = Path(genome_file)
    return str(path.with_name(f"{path.stem}.params.yaml"))


def input_mismatch_message(controller: BrainController, got: int, genome_file: str = "") -> str:
    """Explain, once, why observations of the wrong length are ignored and what to run.

    The sim must send ``controller.sensor_inputs`` values: the network's inputs less
    those its frame computes (a phase clock).
    """
    genome, wanted = controller.genome, controller.sensor_inputs
    names = (genome.metadata.get("input_names")
             or [f"input {i}" for i in range(wanted)])
    params = params_file_for(genome_file) if genome_file else "<genome>.params.yaml"
    found = Path(params).is_file()
    text = (f"genome {genome.key} needs {wanted} inputs ({', '.join(names)}) but the "
            f"sim sends {got}: it was started without the settings this genome was evolved "
            f"with (its metadata.sim_settings). Start the sim with them: ros2 run biped_sim sim "
            f"--ros-args --params-file {params}")
    if not found:
        text += (" (write that file with: python -m evolution_manager.deploy --write-params "
                 f"--genome {genome_file or '<genome.json>'})")
    return text + ". Observations of the wrong length are ignored until then."


def genome_request(params) -> dict | None:
    """Return the genome a parameter set asks for (load_controller's arguments), or None."""
    values = {p.name: p.value for p in params}
    if not (values.get("genome_json") or values.get("genome_file")):
        return None
    return {"genome_json": values.get("genome_json", ""),
            "genome_file": values.get("genome_file", "")}


class BrainNode(Node):
    def __init__(self, **kwargs):
        super().__init__("brain", **kwargs)
        ros_contract.declare_executor_parameter(self)
        self.declare_parameter("genome_file", "", ParameterDescriptor(
            description="path of a genome JSON file to run (with its output_map); setting it "
                        "at run time loads it"))
        self.declare_parameter("genome_json", "", ParameterDescriptor(
            description="a genome as JSON text (used by the evolution manager); takes precedence"))
        self.guard = ros_contract.WorkerAuth(self, "brain")  # declares: before the set callbacks

        self.controller = None
        self.genome_key = None
        self.current_episode = None
        self.last_answer = None  # (tag, targets message)
        self.last_step = None    # step of the last observation taken
        self.episode_counters: dict[str, int] = {}  # sim nonce -> newest episode number seen
        self.loaded_json = ""    # genome_json of the genome in charge (a re-send changes nothing)
        self.told_no_genome = False
        self.genome_file = ""
        self.told_mismatch = False  # the wrong-length error is said once per genome
        initial = genome_request([self.get_parameter("genome_json"),
                                  self.get_parameter("genome_file")])
        if initial:
            try:
                self._install(load_controller(**initial), initial["genome_file"])
            except LOAD_ERRORS as exc:
                self.get_logger().error(f"no genome loaded: {exc}")
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self.pub_targets = ros_contract.publisher(self, "target_angles")
        ros_contract.subscription(self, "foot_contacts", self._on_inputs)
        self.guard.start()

    # ------------------------------------------------------------------ genomes

    def _install(self, controller: BrainController, genome_file: str = "") -> None:
        self.controller = controller
        self.genome_key = getattr(controller.genome, "key", None)
        self.genome_file = genome_file
        self.told_mismatch = False
        self.current_episode = None
        self.last_answer = None
        self.get_logger().info(f"genome {self.genome_key} loaded")

    def _validate_parameters(self, params) -> SetParametersResult:
        """Accept or refuse a set (on-set callback): no change to the node's state."""
        authorized = self.guard.authorize(params)
        if not authorized.successful:
            return authorized
        request = genome_request(params)
        if request is not None and not self._is_loaded(request):
            try:
                load_controller(**request)
            except LOAD_ERRORS as exc:
                self.get_logger().error(f"refused: {exc}; keeping genome {self.genome_key}")
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params) -> None:
        """Install the genome of a set that succeeded (post-set callback)."""
        request = genome_request(params)
        if request is not None and not self._is_loaded(request):
            try:
                self._install(load_controller(**request),
                              "" if request["genome_json"] else request["genome_file"])
                self.loaded_json = request["genome_json"]
            except LOAD_ERRORS as exc:  # genome_file changed on disk since it was validated
                self.get_logger().error(f"not loaded: {exc}; keeping genome {self.genome_key}")
        self.guard.applied(params)  # the ack, once the genome is in charge

    def _is_loaded(self, request: dict) -> bool:
        return bool(request["genome_json"]) and request["genome_json"] == self.loaded_json

    # -------------------------------------------------------------------- steps

    def _on_inputs(self, msg) -> None:
        reason = self._take(msg)
        if reason:  # counted, never logged one by one: a flood must cost no log calls
            self.guard.reject(reason)

    def _take(self, msg) -> str:
        """Answer one observation; return why it was not taken ('' if it was)."""
        if self.controller is None:
            if not self.told_no_genome:
                self.told_no_genome = True
                self.get_logger().warning("no genome loaded yet; set genome_file or genome_json")
            return "no_genome"
        secret = self.guard.secret
        if not ros_contract.array_mac_ok(msg, secret, auth.OBSERVATION):
            return "rejected_mac"
        label = msg.layout.dim[0].label if msg.layout.dim else ""
        if self.last_answer is not None and label and label == self.last_answer[0]:
            self.pub_targets.publish(self.last_answer[1])  # a re-sent observation
            return ""
        if len(msg.data) != self.controller.sensor_inputs:
            self._wrong_length(len(msg.data))
            return "wrong_length"
        if ros_contract.check_array(msg, self.controller.sensor_inputs):
            return "malformed"
        tag = ros_contract.array_step(msg)
        if secret is not None and not self._in_sequence(label, tag):
            return "out_of_order"
        episode = tag[0] if tag else None
        if episode != self.current_episode or (tag and tag[1] == 0):
            self.controller.reset()
            self.current_episode = episode
        self.last_step = tag[1] if tag else None
        targets = self.controller(np.asarray(msg.data, dtype=np.float64))
        answer = ros_contract.signed_array(targets, label, secret, auth.TARGETS)
        self.last_answer = (label, answer)
        self.pub_targets.publish(answer)
        return ""

    def _in_sequence(self, label: str, tag) -> bool:
        """Whether an authenticated observation continues the episode (replays do not)."""
        if tag is None:
            return False
        episode, step = tag
        if step == 0:
            return self._is_new_episode(episode)
        if episode != self.current_episode or self.last_step is None:
            return False
        if label.startswith(REALTIME_TAG_PREFIX):  # free-running: a step may be missed
            return step > self.last_step
        return step == self.last_step + 1

    def _is_new_episode(self, episode: str) -> bool:
        nonce, _sep, number = episode.rpartition("-")  # the sim's "<nonce>-<counter>"
        if not number.isdigit():
            return episode != self.current_episode
        if int(number) <= self.episode_counters.get(nonce, -1):
            return False
        self.episode_counters[nonce] = int(number)
        return True

    def _wrong_length(self, got: int) -> None:
        if not self.told_mismatch:
            self.told_mismatch = True
            self.get_logger().error(input_mismatch_message(self.controller, got,
                                                           self.genome_file))


def main(args=None) -> int:
    """Run the brain node (``ros2 run neat_brain brain``)."""
    return ros_contract.run_nodes(BrainNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
