"""From network outputs to joint target angles.

The network's sigmoid outputs lie in (0, 1); :class:`OutputMap` maps each one
linearly onto an angle range ``[lower, upper]`` for its joint.  Which range is
the task's business, not the brain's: the evolution manager computes it once
per run (``evolution_manager.run_config.output_map_for``) and attaches it to
every genome that leaves the manager as ``genome.output_map``.  Here the map is
only read: :meth:`BrainController.from_genome` refuses a genome without one.

The map also names the network's *frame* (``brain.frame``).  ``sides`` (the paper):
input 0 is the left foot's flag, input 1 the right's, and the outputs are the
targets in JOINT_NAMES order.  ``stance_swing``: the network sees and drives the
legs by role instead: input 0 is the stance foot's flag and input 1 the swing
foot's, and the outputs are in JOINT_NAMES order with ``left_`` read as the stance
side and ``right_`` as the swing side.  The roles swap when the swing foot lands:
its flag turns +1 after at least ``min_swing_steps`` steps at -1 (shorter dips are
heel-strike flicker).  The left leg is the stance leg at the start.  The frame is a
one-bit memory of the flags' history that a network could evolve for itself; it
adds no sensor.

With ``phase_steps`` N > 0 the frame also gives the network one more input, last:
``stance_phase`` = 2 min(1, n / N) - 1, n being the control steps since the roles
last swapped (since the last landing; the start counts as one).  It runs from -1
at a landing to +1 N steps later and stays there.  Between landings the flags are
constant, so without it a network's targets settle within a few steps and the gait
is a passive fall between landings; with it the targets can move through a stance
(push off late, retract the swing leg).  It is a clock started by the flags, not a
sensor: a function of the flags' history and the brain's own step count (one
update per control step), which the frame already keeps.
"""

from __future__ import annotations

import numpy as np

from msg_config.interface import JOINT_NAMES
from neat_brain.genome import FRAMES, Genome
from neat_brain.network import RecurrentNetwork

DEFAULT_MIN_SWING_STEPS = 6        # 100 ms at 60 Hz control
# The inputs a frame adds after the sensors' (phase_steps > 0): their names.
PHASE_INPUT_NAMES = ("stance_phase",)


def mirrored_joints(names=JOINT_NAMES) -> list[int]:
    """Return the index of each joint's counterpart on the other side (the neck's own)."""
    index = {name: i for i, name in enumerate(names)}
    swap = {"left_": "right_", "right_": "left_"}
    return [index[next((swap[side] + name[len(side):] for side in swap if name.startswith(side)),
                       name)] for name in names]


NO_OUTPUT_MAP = (
    "{source}: the genome has no output_map, so nothing says which joint angle each output "
    "asks for. Only genomes exported by evolution_manager carry it: a run's champion.json or "
    "champions/gen-*.json, or evolution_manager.biped_task.genome_payload(genome, run_config) "
    "for a genome of your own")


class MissingOutputMap(ValueError):
    """A genome without the ``output_map`` that a brain needs to drive joints."""


class OutputMap:
    """``target = lower + y * (upper - lower)`` per joint, y in (0, 1)."""

    def __init__(self, lower, upper, frame: str = "sides",
                 min_swing_steps: int = DEFAULT_MIN_SWING_STEPS, phase_steps: int = 0):
        self.lower = np.array(lower, dtype=np.float64).reshape(-1)
        self.upper = np.array(upper, dtype=np.float64).reshape(-1)
        if frame not in FRAMES:
            raise ValueError(f"output map: frame must be one of {', '.join(FRAMES)}, "
                             f"got {frame!r}")
        if frame != "sides" and self.lower.size != len(JOINT_NAMES):
            raise ValueError(f"output map: frame {frame} needs {len(JOINT_NAMES)} joints")
        if phase_steps and frame != "stance_swing":
            raise ValueError("output map: phase_steps needs the stance_swing frame")
        self.frame, self.min_swing_steps = frame, int(min_swing_steps)
        self.phase_steps = int(phase_steps)
        if self.lower.shape != self.upper.shape:
            raise ValueError(f"output map: lower has {self.lower.size} values, "
                             f"upper {self.upper.size}")
        if not (np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper))):
            raise ValueError("output map: bounds must be finite")
        if np.any(self.upper <= self.lower):
            raise ValueError("output map: every upper bound must exceed its lower bound")

    @classmethod
    def of_genome(cls, genome: Genome, source: str = "genome") -> "OutputMap":
        """Read the map stored in the genome; :class:`MissingOutputMap` if it has none."""
        if genome.output_map is None:
            raise MissingOutputMap(NO_OUTPUT_MAP.format(source=source))
        return cls.from_dict(genome.output_map)

    def __call__(self, outputs) -> np.ndarray:
        """Target angles for network outputs in (0, 1)."""
        outputs = np.asarray(outputs, dtype=np.float64)
        return self.lower + outputs * (self.upper - self.lower)

    def to_dict(self) -> dict:
        """Give the map as genome JSON stores it (the frame only when it is not ``sides``)."""
        data = {"lower": [float(v) for v in self.lower], "upper": [float(v) for v in self.upper]}
        if self.frame != "sides":
            data["frame"] = {"kind": self.frame, "min_swing_steps": self.min_swing_steps}
            if self.phase_steps:   # written only when used: earlier files stay as they were
                data["frame"]["phase_steps"] = self.phase_steps
        return data

    @classmethod
    def from_dict(cls, data: dict) -> "OutputMap":
        """Build the map from its genome JSON form."""
        frame = data.get("frame") or {"kind": "sides"}
        return cls(data["lower"], data["upper"], frame["kind"],
                   frame.get("min_swing_steps", DEFAULT_MIN_SWING_STEPS),
                   frame.get("phase_steps", 0))

    def make_frame(self) -> "StanceSwingFrame | None":
        """Return the network's frame state (None for ``sides``: nothing to translate)."""
        if self.frame != "stance_swing":
            return None
        return StanceSwingFrame(self.min_swing_steps, self.phase_steps)

    def added_input_names(self) -> tuple[str, ...]:
        """Name the network inputs the frame adds after the sensors' (none without a phase)."""
        return PHASE_INPUT_NAMES if self.phase_steps else ()

    def __len__(self) -> int:
        """Return the number of joints mapped."""
        return self.lower.size


class StanceSwingFrame:
    """Which leg is the stance leg, and the translation between body and network order.

    Feed it every step's inputs (the two foot flags first, left then right) before
    the network step; its outputs go back to JOINT_NAMES order after it.
    """

    MIRROR = mirrored_joints()

    def __init__(self, min_swing_steps: int = DEFAULT_MIN_SWING_STEPS, phase_steps: int = 0):
        self.min_swing_steps = min_swing_steps
        self.phase_steps = phase_steps
        self.reset()

    def reset(self) -> None:
        """Left leg in stance, the swing foot not yet lifted (a new episode)."""
        self.stance_is_right = False
        self.swing_off_steps = 0
        self.swaps = 0                  # landings that swapped the roles, this episode
        self.steps_since_swap = 0       # the phase clock (the start counts as a landing)

    def inputs(self, inputs) -> list[float]:
        """Update the roles from this step's flags; the inputs in stance/swing order."""
        values = [float(v) for v in inputs]
        swing_flag = values[0] if self.stance_is_right else values[1]
        if swing_flag < 0.0:
            self.swing_off_steps += 1
        else:
            if self.swing_off_steps >= self.min_swing_steps:   # the swing foot landed
                self.stance_is_right = not self.stance_is_right
                self.swaps += 1
                self.steps_since_swap = 0
            self.swing_off_steps = 0
        if self.stance_is_right:
            values[0], values[1] = values[1], values[0]
        if self.phase_steps:
            values.append(2.0 * min(1.0, self.steps_since_swap / self.phase_steps) - 1.0)
        self.steps_since_swap += 1
        return values

    def outputs(self, outputs) -> np.ndarray:
        """Reorder a network step's result (stance side as left) into JOINT_NAMES order."""
        outputs = np.asarray(outputs, dtype=np.float64)
        return outputs[self.MIRROR] if self.stance_is_right else outputs


class BrainController:
    """A genome driving joints: inputs -> one network step -> target angles.

    Calling it with an observation (anything with an ``.inputs`` attribute) or a
    plain array runs exactly one :meth:`RecurrentNetwork.step`.
    """

    def __init__(self, genome: Genome, output_map: OutputMap):
        if len(output_map) != genome.num_outputs:
            raise ValueError(f"output map has {len(output_map)} joints but the genome has "
                             f"{genome.num_outputs} outputs")
        self.genome = genome
        self.output_map = output_map
        self.network = RecurrentNetwork.from_genome(genome)
        self.frame = output_map.make_frame()
        added = len(output_map.added_input_names())
        if genome.num_inputs < added:
            raise ValueError(f"output map's frame adds {added} input(s) but the genome has "
                             f"{genome.num_inputs}")
        # What the sim must send: the network's inputs less those the frame adds.
        self.sensor_inputs = genome.num_inputs - added

    @classmethod
    def from_genome(cls, genome: Genome, source: str = "genome") -> "BrainController":
        """Drive the genome with the map it carries; :class:`MissingOutputMap` if it has none."""
        return cls(genome, OutputMap.of_genome(genome, source))

    def reset(self) -> None:
        """Clear the network's state and the frame's roles (a new episode)."""
        self.network.reset()
        if self.frame is not None:
            self.frame.reset()

    def __call__(self, observation) -> np.ndarray:
        """Target angles for one observation (one network step)."""
        inputs = getattr(observation, "inputs", observation)
        if self.frame is None:
            return self.output_map(self.network.step(inputs))
        outputs = self.network.step(self.frame.inputs(inputs))
        return self.output_map(self.frame.outputs(outputs))
