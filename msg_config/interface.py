"""The node graph's contract, as plain data (no ROS import).

Topic names, message/service type names, QoS, joint order and the lockstep
tag format are defined here once; ``msg_config.ros`` turns them into rclpy
objects and every node imports from there.  All names are relative, so a
worker pair lives in its own namespace (``/w0/biped/...``) when started with
``-r __ns:=/w0``.
"""

from __future__ import annotations

from dataclasses import dataclass

# Joint order used by every array of joint values in the project: target
# angles (Float64MultiArray, ros2_control forward-command convention), the
# JointState message, the genome's output neurons and the model YAML.
JOINT_NAMES: tuple[str, ...] = (
    "neck",
    "left_shoulder", "left_elbow",
    "right_shoulder", "right_elbow",
    "left_hip", "left_knee", "left_ankle",
    "right_hip", "right_knee", "right_ankle",
)
NUM_JOINTS = len(JOINT_NAMES)

# Body (link) order of the skeleton: 12 boxes.
BODY_NAMES: tuple[str, ...] = (
    "torso", "head",
    "left_upper_arm", "left_forearm",
    "right_upper_arm", "right_forearm",
    "left_thigh", "left_shank", "left_foot",
    "right_thigh", "right_shank", "right_foot",
)
NUM_BODIES = len(BODY_NAMES)

# The paper's two network inputs, in this order.
FOOT_FLAG_NAMES: tuple[str, ...] = ("left_foot", "right_foot")
FLAG_CONTACT = 1.0
FLAG_NO_CONTACT = -1.0


@dataclass(frozen=True)
class Endpoint:
    """One topic or service of the graph."""

    name: str          # relative name (namespace is prepended by ROS)
    type: str          # ROS interface type, package/kind/Name
    qos: str           # key into QOS_PROFILES ("" for services)
    doc: str


@dataclass(frozen=True)
class QosSpec:
    reliability: str   # "reliable" | "best_effort"
    durability: str    # "volatile" | "transient_local"
    depth: int
    doc: str


QOS_PROFILES: dict[str, QosSpec] = {
    # Lockstep traffic: never drop a step.  The writer keeps the last 1000 samples for
    # retransmission, so a third reader that falls behind (deploy --bag, `ros2 bag
    # record` on a loaded machine) still gets every step; KEEP_LAST never blocks the
    # writer, so a reader that never acknowledges cannot stall the pair.
    "lockstep": QosSpec("reliable", "volatile", 1000,
                        "per-step exchange between sim and brain"),
    # Telemetry for humans and tools (`ros2 topic echo`): latest value matters.
    "telemetry": QosSpec("reliable", "volatile", 10, "sensor telemetry"),
    # Results and status: a late-joining manager still sees the last one.
    "latched": QosSpec("reliable", "transient_local", 1, "last value kept for late joiners"),
    # /clock follows the ROS convention (rosgraph_msgs/Clock, best effort is common
    # but reliable keeps lockstep sim time exact for use_sim_time nodes).
    "clock": QosSpec("reliable", "volatile", 10, "simulation time"),
    # Worker status: transient local so a manager that subscribes late still sees each
    # node's last status; depth 10 so the sim's and the brain's (two writers) both arrive.
    "status": QosSpec("reliable", "transient_local", 10, "worker ready signals and acks"),
}

TOPICS: dict[str, Endpoint] = {
    "foot_contacts": Endpoint(
        "biped/foot_contacts", "std_msgs/msg/Float64MultiArray", "lockstep",
        "network inputs, published by the sim once per control step: [left, right] foot "
        "contact flags (+1 touching, -1 not), followed by the extra sensor inputs when "
        "`inputs.extra` is configured; layout.dim[0].label carries the step tag "
        "(lockstep:<episode>:<step>, or realtime:<episode>:<step> in realtime mode)"),
    "target_angles": Endpoint(
        "biped/target_angles", "std_msgs/msg/Float64MultiArray", "lockstep",
        "11 muscle target angles (rad) in JOINT_NAMES order, subscribed by the sim; in "
        "lockstep layout.dim[0].label must carry the tag of the step it answers"),
    "joint_states": Endpoint(
        "biped/joint_states", "sensor_msgs/msg/JointState", "telemetry",
        "joint angles (rad), velocities (rad/s) and muscle torques (N m), JOINT_NAMES order"),
    "feet_x": Endpoint(
        "biped/feet_x", "std_msgs/msg/Float64MultiArray", "telemetry",
        "[L_x, R_x]: x of the left and right foot relative to their start (m)"),
    "center_of_mass": Endpoint(
        "biped/center_of_mass", "geometry_msgs/msg/PointStamped", "telemetry",
        "whole-body centre of mass in the world frame (m)"),
    "episode": Endpoint(
        "biped/episode", "diagnostic_msgs/msg/DiagnosticStatus", "latched",
        "summary of the last finished episode: message = termination reason, values = "
        "episode_id, steps, fitness, left_x, right_x (floats as exact repr strings)"),
    "status": Endpoint(
        "biped/status", "diagnostic_msgs/msg/DiagnosticStatus", "status",
        "worker status: name = sim or brain, values = instance (random per process), pid, "
        "applied (the last settings counter taken), reject counters and, with a secret, a "
        "MAC; published at start-up (the ready signal), after each authorized settings "
        "change (the ack), when reject counters changed (at most once per "
        "report_period_s) and, from the sim while an episode advances, its episode_id "
        "and step about every resend_period_s (what the progress deadlines of evolve "
        "and deploy count from)"),
    "clock": Endpoint(
        # Relative like the rest: a sim in the root namespace publishes /clock, each
        # worker pair its own /wK/clock (W sims on one /clock would interleave times).
        "clock", "rosgraph_msgs/msg/Clock", "clock",
        "simulation time, for nodes run with use_sim_time:=true"),
    "markers": Endpoint(
        # Latched: a viewer started later (RViz, Foxglove) still draws the last pose.
        "biped/markers", "visualization_msgs/msg/MarkerArray", "latched",
        "the skeleton for RViz / Foxglove: one CUBE marker per body (namespace "
        "`biped`, id = BODY_NAMES index, frame `world`), every round(control_hz / "
        "markers.rate_hz) control steps in realtime mode, in lockstep too with "
        "markers.in_lockstep"),
}

SERVICES: dict[str, Endpoint] = {
    "reset": Endpoint(
        "biped/reset", "std_srvs/srv/Trigger", "",
        "reset the skeleton to the standing pose and start a new episode; the response "
        "message is the new episode id"),
}

# Step tagging.  Standard message types have no step field, so the sim and
# brain write "<prefix><episode_id>:<step>" into layout.dim[0].label of each
# Float64MultiArray.  In lockstep the prefix is "lockstep:" and the sim only
# applies targets whose tag equals the step it is waiting on; anything else
# (stale, duplicated, untagged, stray) is dropped.  In realtime the sim labels
# its observations "realtime:<episode_id>:<step>" (information only: it takes
# whatever targets arrive); the brain uses either to reset at a new episode.
# The executors a node process can spin with (its read-only `executor` parameter):
# rclpy's EventsExecutor (the default) and its SingleThreadedExecutor.
EXECUTORS = ("events", "single_threaded")

LOCKSTEP_TAG_PREFIX = "lockstep:"
REALTIME_TAG_PREFIX = "realtime:"
# The target messages a sim did not take, counted per episode in its summary (biped/episode):
# wrong or no tag (stale, duplicate, stray), right tag but no or a wrong MAC (with a
# secret), right tag and MAC but not 11 finite values.  A realtime sim adds late_targets.
SUMMARY_REJECT_COUNTS = ("dropped_messages", "rejected_mac", "malformed_messages")


def make_tag(episode_id: str, step: int, prefix: str = LOCKSTEP_TAG_PREFIX) -> str:
    """Return the label of step ``step`` of an episode (lockstep unless told otherwise)."""
    return f"{prefix}{episode_id}:{step}"


def parse_tag(label: str, prefix: str = LOCKSTEP_TAG_PREFIX) -> tuple[str, int] | None:
    """(episode_id, step) from a label with this prefix (lockstep by default), or None."""
    if not label.startswith(prefix):
        return None
    body = label[len(prefix):]
    episode_id, sep, step = body.rpartition(":")
    if not sep or not episode_id or not step.isdigit():
        return None
    return episode_id, int(step)


def parse_any_tag(label: str) -> tuple[str, int] | None:
    """(episode_id, step) from a lockstep or a realtime label, or None."""
    return parse_tag(label) or parse_tag(label, REALTIME_TAG_PREFIX)
