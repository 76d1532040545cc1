"""From network outputs to joint target angles.

The network's sigmoid outputs lie in (0, 1); :class:`OutputMap` maps each one
linearly onto an angle range ``[lower, upper]`` for its joint.  The default
range is *wider* than the joint limits ("widened"): the paper's third early
termination rule (a target angle outside the joint limits ends the episode)
only means something if a network can actually ask for such an angle.  The
alternative ("limits") maps exactly onto the joint limits.
"""

from __future__ import annotations

import math

import numpy as np

from neat_brain.genome import Genome
from neat_brain.network import RecurrentNetwork

OUTPUT_MAP_MODES = ("widened", "limits")
DEFAULT_MARGIN = 0.05  # the brain's default too (BrainConfig.output_margin; see README)


class OutputMap:
    """``target = lower + y * (upper - lower)`` per joint, y in (0, 1)."""

    def __init__(self, lower, upper):
        self.lower = np.array(lower, dtype=np.float64).reshape(-1)
        self.upper = np.array(upper, dtype=np.float64).reshape(-1)
        if self.lower.shape != self.upper.shape:
            raise ValueError(f"output map: lower has {self.lower.size} values, "
                             f"upper {self.upper.size}")
        if not (np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper))):
            raise ValueError("output map: bounds must be finite")
        if np.any(self.upper <= self.lower):
            raise ValueError("output map: every upper bound must exceed its lower bound")

    @classmethod
    def from_limits(cls, joint_lower, joint_upper, mode: str = "widened",
                    margin: float = DEFAULT_MARGIN) -> "OutputMap":
        """Map built from joint limits.

        ``mode="widened"`` extends the range by ``margin`` times its width on
        each side (e.g. margin 0.25: a joint with limits [-1, 1] maps onto
        [-1.5, 1.5], so 1/3 of the output range lies outside the limits);
        ``mode="limits"`` maps exactly onto the limits.
        """
        lower = np.array(joint_lower, dtype=np.float64).reshape(-1)
        upper = np.array(joint_upper, dtype=np.float64).reshape(-1)
        if mode not in OUTPUT_MAP_MODES:
            raise ValueError(f"output map mode must be one of {OUTPUT_MAP_MODES}, got {mode!r}")
        if mode == "limits":
            return cls(lower, upper)
        if not (math.isfinite(margin) and margin >= 0):
            raise ValueError(f"output map margin must be a finite number >= 0, got {margin!r}")
        width = upper - lower
        return cls(lower - margin * width, upper + margin * width)

    @classmethod
    def from_genome_or_limits(cls, genome: Genome, joint_lower, joint_upper,
                              mode: str = "widened", margin: float = DEFAULT_MARGIN
                              ) -> "OutputMap":
        """The genome's stored ``output_map`` if it has one, else :meth:`from_limits`."""
        if genome.output_map is not None:
            return cls.from_dict(genome.output_map)
        return cls.from_limits(joint_lower, joint_upper, mode=mode, margin=margin)

    def __call__(self, outputs) -> np.ndarray:
        outputs = np.asarray(outputs, dtype=np.float64)
        return self.lower + outputs * (self.upper - self.lower)

    def to_dict(self) -> dict:
        return {"lower": [float(v) for v in self.lower], "upper": [float(v) for v in self.upper]}

    @classmethod
    def from_dict(cls, data: dict) -> "OutputMap":
        return cls(data["lower"], data["upper"])

    def __len__(self) -> int:
        return self.lower.size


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

    def reset(self) -> None:
        self.network.reset()

    def __call__(self, observation) -> np.ndarray:
        inputs = getattr(observation, "inputs", observation)
        return self.output_map(self.network.step(inputs))
