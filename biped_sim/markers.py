"""The skeleton as boxes for a viewer (RViz, Foxglove): one box per body, no ROS import.

:func:`body_boxes` gives, for each of the 12 bodies in BODY_NAMES order, its
name, the box's full size along its own x, y, z (m), the box centre in the
world frame (m) and the box's orientation as a quaternion (x, y, z, w): what
a ``visualization_msgs/Marker`` CUBE needs.  The sim node only copies these
into the message (``biped_sim.node``), so the geometry is tested without ROS.

:func:`marker_every` turns the ``markers.rate_hz`` parameter into a number of
control steps: markers follow sim time (one set every N steps), so in
lockstep a recorded episode holds the same markers however fast it ran, and in
realtime mode, where a step takes one control period of wall time, the rate
is ``rate_hz`` in wall time too.
"""

from __future__ import annotations

from dataclasses import dataclass

from biped_sim.bullet import pybullet as p
# The box geometry is the URDF's own (same function), so a marker is exactly
# the box that collides.
from biped_sim.skeleton import COLORS, _body_geometry, body_layer
from msg_config.interface import BODY_NAMES


@dataclass(frozen=True)
class BodyBox:
    """One body's box in the world: what a CUBE marker shows."""

    name: str
    size: tuple[float, float, float]                 # full extents along the box's x, y, z (m)
    position: tuple[float, float, float]             # box centre, world frame (m)
    orientation: tuple[float, float, float, float]   # quaternion x, y, z, w
    color: tuple[float, float, float, float]         # r, g, b, a (0..1)


def box_geometry(model) -> list[tuple[str, tuple, tuple]]:
    """(name, box centre in the body's link frame, box size) per body, BODY_NAMES order."""
    out = []
    for name in BODY_NAMES:
        _com, centre, size = _body_geometry(model, name)
        out.append((name, tuple(float(c) for c in centre), tuple(float(s) for s in size)))
    return out


def body_boxes(skeleton, geometry: list | None = None) -> list[BodyBox]:
    """Each body's box where the skeleton stands now (``geometry``: box_geometry, cached)."""
    geometry = geometry or box_geometry(skeleton.model)
    # Link frames (indices 4, 5), not the COM frames: the URDF places each box in
    # its link frame.  Forward kinematics recomputed: a reset moves the joints
    # without a physics step.
    states = p.getLinkStates(skeleton.robot, skeleton.body_links, computeForwardKinematics=1,
                             physicsClientId=skeleton.client)
    boxes = []
    for (name, centre, size), state in zip(geometry, states):
        position, orientation = p.multiplyTransforms(state[4], state[5], centre, (0, 0, 0, 1))
        boxes.append(BodyBox(name, size, tuple(float(v) for v in position),
                             tuple(float(v) for v in orientation),
                             tuple(float(c) for c in COLORS[body_layer(name)])))
    return boxes


def marker_every(rate_hz: float, control_hz: float) -> int:
    """Control steps between two marker sets at ``rate_hz`` (0: never, at most every step)."""
    if rate_hz <= 0:
        return 0
    return max(1, round(control_hz / rate_hz))
