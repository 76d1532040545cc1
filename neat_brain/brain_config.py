"""Settings of the brain: how network outputs become muscle target angles."""

from __future__ import annotations

from dataclasses import dataclass

from msg_config.config import setting
from neat_brain.controller import DEFAULT_MARGIN, OUTPUT_MAP_MODES


@dataclass(frozen=True)
class BrainConfig:
    output_map: str = setting(
        "widened", choices=OUTPUT_MAP_MODES,
        doc="map the sigmoid's (0, 1) onto a range wider than each joint's limits (the "
            "paper: targets can leave the limits, which the third termination rule "
            "punishes) or exactly onto the limits")
    output_margin: float = setting(
        DEFAULT_MARGIN, minimum=0.0, maximum=5.0,
        doc="with output_map=widened: extra range on each side, as a fraction of the "
            "joint's range of motion")
