"""ROS 2 node `sim`: the PyBullet skeleton and its muscles on the graph.

Thin wrapper over :class:`biped_sim.episode.EpisodeRunner`: the runner owns the
physics, the muscle PID, the sensors and the termination rules; this node only
moves its inputs and outputs over topics (names, types and QoS from
msg_config) and maps its config sections onto ROS parameters.

Modes
- ``lockstep`` (default): one control step per target message.  The sim
  publishes the observation of step k on ``biped/foot_contacts`` tagged
  ``lockstep:<episode>:<k>`` and applies only a target message carrying that
  exact tag; stale, duplicated, untagged or stray messages are dropped (and
  counted).  An observation still unanswered after a whole ``resend_period_s``
  is re-sent each period, so discovery delays, a lost sample and a restarted
  brain cannot stall it; a step that waits 10 periods is logged once.
- ``realtime``: a timer steps the physics at the control rate with the latest
  well-formed targets (the standing pose until the first arrives).  Its
  observations are labelled ``realtime:<episode>:<k>`` (no lockstep: any
  well-formed target message is taken, none is dropped).  A step taken before
  the answer to the previous step's observation arrived is *late*: it acts on
  older targets, a control step (or more) of latency that lockstep never has.
  The summary's ``late_targets`` counts them (realtime mode only).

Episodes
- At start-up the sim starts the first episode by itself when ``autostart``
  is true (the default; ``autostart:=false``: nothing runs until a
  ``biped/reset`` call).  In lockstep that episode waits at step 0, re-sending
  its observation, until a brain answers.  Each start and end is logged.
- ``biped/reset`` starts a new episode at once (a running one is abandoned,
  with no summary) and answers with its id.
- When an episode ends its summary goes out on ``biped/episode`` and, unless
  ``auto_reset`` is true, the per-step topics fall silent until the next reset.

``dropped_messages`` in a summary counts, for that episode only (from its
start to its end), the target messages the lockstep sim did not apply because
their tag was not the step it was waiting on: answers to an earlier step or
episode (typically the brain's cached answer to a re-sent observation that
arrives after the step was taken), duplicates, untagged messages and other
publishers' messages.  ``rejected_mac`` counts those with the right tag but
no or a wrong MAC, ``malformed_messages`` those with the right tag (and MAC)
but not 11 finite values; realtime mode drops nothing by tag.  Rejects are
counted, never logged one by one (a flood would cost a log call per message):
one line per episode names them, and the status topic reports the totals.

Authentication (:mod:`msg_config.auth`): with a secret (the manager's, for a
spawned worker, or ``secret_file``) every observation and summary carries a
MAC, only target messages with a valid MAC are applied, and only settings
changes signed by the manager for this process's instance are taken.  Without
one, everything is as above and unauthenticated.
"""

from __future__ import annotations

import secrets
import sys
from collections import Counter

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from biped_sim.config import EpisodeConfig, InputsConfig, SimConfig
from biped_sim.episode import EpisodeRunner
from biped_sim.markers import body_boxes, marker_every
from msg_config import auth
from msg_config import ros as ros_contract
from msg_config.config import ConfigError
from msg_config.interface import (JOINT_NAMES, LOCKSTEP_TAG_PREFIX, NUM_JOINTS,
                                  REALTIME_TAG_PREFIX, SUMMARY_REJECT_COUNTS)

SECTIONS = (("sim", SimConfig), ("episode", EpisodeConfig), ("inputs", InputsConfig))
SECTION_PREFIXES = frozenset(prefix for prefix, _cls in SECTIONS)
# A lockstep step that waits this many re-send periods is logged (once per step).
RESENDS_BEFORE_WARNING = 10


def build_runner(sections: dict) -> EpisodeRunner:
    return EpisodeRunner(sim=sections["sim"], episode=sections["episode"],
                         inputs=sections["inputs"])


def check_node_settings(overrides: dict) -> None:
    """Raise ConfigError for a node setting of the wrong type or out of range."""
    scalar = {"telemetry_every": int, "auto_reset": bool, "frame_id": str}
    for name, cast in scalar.items():
        if name in overrides and not isinstance(overrides[name], cast):
            raise ConfigError("ROS parameters", name, cast.__name__, overrides[name])
    if overrides.get("telemetry_every", 0) < 0:
        raise ConfigError("ROS parameters", "telemetry_every", "an integer >= 0",
                          overrides["telemetry_every"])
    check_marker_settings(overrides)


def check_marker_settings(overrides: dict) -> None:
    """Raise ConfigError for a markers.* setting of the wrong type or out of range."""
    if "markers.in_lockstep" in overrides and not isinstance(overrides["markers.in_lockstep"],
                                                             bool):
        raise ConfigError("ROS parameters", "markers.in_lockstep", "bool",
                          overrides["markers.in_lockstep"])
    if "markers.rate_hz" in overrides:
        rate = overrides["markers.rate_hz"]
        if isinstance(rate, bool) or not isinstance(rate, float) or not 0.0 <= rate <= 1000.0:
            raise ConfigError("ROS parameters", "markers.rate_hz",
                              "a double in [0.0, 1000.0] (0.0: no markers)", rate)


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__("sim", **kwargs)
        ros_contract.declare_executor_parameter(self)
        self._declare_parameters()
        self.guard = ros_contract.WorkerAuth(self, "sim")  # before the set callbacks: it declares
        self.sections = self._read_sections()
        self.runner = build_runner(self.sections)
        self._settings_pending = False  # section parameters set since the last reset
        self.mode = self.get_parameter("mode").value
        self.telemetry_every = int(self.get_parameter("telemetry_every").value)
        self.auto_reset = bool(self.get_parameter("auto_reset").value)
        self._read_marker_settings()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self.episode_id = ""
        self.episode_counter = 0
        self.nonce = secrets.token_hex(3)  # stale tags from an earlier sim process never match
        self.pending_obs = None
        self.active = False
        self.rejects = Counter()  # messages not taken in the current episode, per reason
        self.last_targets = None
        self.answered_step = None   # realtime: the observation step last_targets answer
        self.late_targets = 0       # realtime: steps taken without the answer to the last one
        self._waiting_on = ("", -1)   # (episode, step) pending at the last re-send tick
        self._resends = 0

        self._make_interfaces()
        self.guard.start()
        period = 1.0 / self.sections["sim"].control_hz
        if self.mode == "realtime":
            self.create_timer(period, self._realtime_tick)
        self.create_timer(float(self.get_parameter("resend_period_s").value), self._resend_pending)
        self.get_logger().info(
            f"sim ready: mode={self.mode}, {self.sections['sim'].physics_hz:g} Hz physics, "
            f"{self.sections['sim'].control_hz:g} Hz control, "
            f"max_steps={self.sections['episode'].max_steps}, "
            f"inputs {list(self.runner.input_names)}")
        if self.get_parameter("autostart").value:
            self.start_episode("at start-up (autostart:=true)" + (
                "; step 0 waits for a brain on biped/target_angles" * (self.mode == "lockstep")))
        else:
            self.get_logger().info("no episode yet (autostart:=false): call biped/reset")

    # ------------------------------------------------------------------ set-up

    def _declare_parameters(self) -> None:
        self.declare_parameter("mode", "lockstep", ParameterDescriptor(
            description="lockstep: one control step per tagged target message (deterministic); "
                        "realtime: free-running at the control rate with the latest targets",
            additional_constraints="lockstep or realtime", read_only=True))
        self.declare_parameter("telemetry_every", 1, ParameterDescriptor(
            description="publish joint_states, feet_x, center_of_mass and clock every N control "
                        "steps (0: only at episode end)"))
        self.declare_parameter("auto_reset", False, ParameterDescriptor(
            description="start a new episode as soon as one ends (for watching a brain)"))
        self.declare_parameter("autostart", True, ParameterDescriptor(
            description="start the first episode at start-up (in lockstep it waits at step 0 "
                        "for a brain); false: no episode until a biped/reset call",
            read_only=True))
        self.declare_parameter("resend_period_s", 0.5, ParameterDescriptor(
            description="lockstep: re-send the pending observation this often while waiting",
            read_only=True))
        self.declare_parameter("frame_id", "world", ParameterDescriptor(
            description="frame of center_of_mass"))
        self._declare_marker_parameters()
        for prefix, cls in SECTIONS:
            ros_contract.declare_section(self, cls, prefix)

    def _read_sections(self, overrides: dict | None = None) -> dict:
        values = {}
        for prefix, cls in SECTIONS:
            values.update(ros_contract.section_values(self, cls, prefix))
        values.update(overrides or {})
        return {prefix: ros_contract.section_from_parameters(cls, prefix, values)
                for prefix, cls in SECTIONS}

    def _make_interfaces(self) -> None:
        def pub(key):
            return ros_contract.publisher(self, key)
        self.pub_inputs = pub("foot_contacts")
        self.pub_joints = pub("joint_states")
        self.pub_feet = pub("feet_x")
        self.pub_com = pub("center_of_mass")
        self.pub_episode = pub("episode")
        self.pub_clock = pub("clock")
        self.pub_markers = pub("markers")
        self.sub_targets = ros_contract.subscription(self, "target_angles",
                                                     self._on_serialized_targets, serialized=True)
        srv_type, srv_name = ros_contract.service("reset")
        self.create_service(srv_type, srv_name, self._on_reset)

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Accept or refuse a set (on-set callback): no change to the node's state."""
        authorized = self.guard.authorize(params)
        if not authorized.successful:
            return authorized
        overrides = {p.name: p.value for p in params}
        try:
            check_node_settings(overrides)
            self._read_sections(overrides)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        """Take the settings of a set that succeeded (post-set callback)."""
        self.telemetry_every = int(self.get_parameter("telemetry_every").value)
        self.auto_reset = bool(self.get_parameter("auto_reset").value)
        self._read_marker_settings()
        if any(p.name.split(".")[0] in SECTION_PREFIXES for p in params):
            # Read at the next reset, once: a settings service call sets its
            # parameters one by one, and reading the sections costs milliseconds.
            self._settings_pending = True
        self.guard.applied(params)  # the ack, once the set is taken

    def _take_pending_settings(self) -> None:
        """Rebuild the world if sets since the last reset changed its sections."""
        self._settings_pending = False
        sections = self._read_sections()
        if sections != self.sections:
            self.runner.close()
            self.runner = build_runner(sections)
            self.sections = sections

    # ----------------------------------------------------------------- episodes

    def start_episode(self, why: str = "") -> str:
        """Reset the skeleton and start a new episode (a running one is abandoned)."""
        if self._settings_pending:  # the world changes at a reset, never mid-episode
            self._take_pending_settings()
        if self.active and self.pending_obs is not None:
            self.get_logger().info(f"episode {self.episode_id} abandoned at step "
                                   f"{self.pending_obs.step}")
        self.episode_counter += 1
        self.episode_id = f"{self.nonce}-{self.episode_counter}"
        obs = self.runner.reset()
        self.active = True
        self.last_targets = None
        self.answered_step, self.late_targets = None, 0
        self.rejects = Counter()
        if why:
            self.get_logger().info(f"episode {self.episode_id} started {why}")
        self._publish_telemetry(obs)
        self._publish_markers(obs)
        self._publish_observation(obs)
        return self.episode_id

    def _on_reset(self, _request, response):
        response.message = self.start_episode("by biped/reset")
        response.success = True
        return response

    def _on_serialized_targets(self, data: bytes) -> None:
        # A stranger's flood is mostly samples with another tag: dropping them before
        # decoding costs a bytes slice instead of building a Python message each.
        if self._stale_before_decoding(data):
            self._count_reject("dropped_messages")
            return
        msg = ros_contract.decode(self.sub_targets.msg_type, data)
        if msg is None:
            self._count_reject("malformed_messages")
            return
        self._on_targets(msg)

    def _stale_before_decoding(self, data: bytes) -> bool:
        """Whether a sample is one ``_reject_reason`` would drop as stale, told from its bytes."""
        if self.mode != "lockstep":
            return False
        if not self.active or self.pending_obs is None:
            return True
        label = ros_contract.serialized_array_label(data)
        return label is not None and (
            ros_contract.parse_tag(label) != (self.episode_id, self.pending_obs.step))

    def _on_targets(self, msg) -> None:
        reason = self._reject_reason(msg)
        if reason:
            self._count_reject(reason)
            return
        targets = np.asarray(msg.data, dtype=np.float64)
        if self.mode == "lockstep":
            self._advance(targets)
        else:
            self.last_targets = targets
            tag = ros_contract.array_step(msg)
            self.answered_step = tag[1] if tag and tag[0] == self.episode_id else None

    def _count_reject(self, reason: str) -> None:
        # Counted, never logged one by one: a flood must cost no log calls.
        self.rejects[reason] += 1
        self.guard.reject(reason)

    def _reject_reason(self, msg) -> str:
        """Why a target message is not taken ('' if it is); cheap checks first."""
        if self.mode == "lockstep" and (
                not self.active or self.pending_obs is None
                or ros_contract.array_tag(msg) != (self.episode_id, self.pending_obs.step)):
            return "dropped_messages"
        if not ros_contract.array_mac_ok(msg, self.guard.secret, auth.TARGETS):
            return "rejected_mac"
        if ros_contract.check_array(msg, NUM_JOINTS):
            return "malformed_messages"
        return ""

    def _realtime_tick(self) -> None:
        if not self.active:
            return
        if self.pending_obs is not None and self.answered_step != self.pending_obs.step:
            self.late_targets += 1   # the brain's answer to the last observation is not here
        targets = self.last_targets
        if targets is None:
            targets = self.runner.standing_pose
        self._advance(targets)

    def _advance(self, targets: np.ndarray) -> None:
        obs = self.runner.step(targets)
        if self.telemetry_every and obs.step % self.telemetry_every == 0:
            self._publish_telemetry(obs)
        self._publish_markers(obs)
        if self.runner.done:
            self._finish(obs)
        else:
            self._publish_observation(obs)

    def _finish(self, obs) -> None:
        self.active = False
        self.pending_obs = None
        self._publish_telemetry(obs)
        summary = {"episode_id": self.episode_id, **self.runner.result().to_dict(),
                   **{reason: self.rejects[reason] for reason in SUMMARY_REJECT_COUNTS}}
        if self.mode == "realtime":
            summary["late_targets"] = self.late_targets
        self.pub_episode.publish(ros_contract.episode_status(summary, self.guard.secret))
        if self.rejects:  # one line per episode, however many there were
            self.get_logger().warning(f"episode {self.episode_id}: not taken: " + ", ".join(
                f"{reason} {count}" for reason, count in sorted(self.rejects.items())))
        self.get_logger().info(
            f"episode {self.episode_id} ended by {summary['reason']} after {summary['steps']} "
            f"steps: fitness {summary['fitness']:.4f} m"
            + (f"; {summary['late_targets']} steps took late targets"
               if "late_targets" in summary else "")
            + ("" if self.auto_reset else "; call biped/reset for another"))
        if self.auto_reset:
            self.start_episode("by auto_reset")

    def _resend_pending(self) -> None:
        """Report progress; re-send an observation that waited a whole period (lockstep).

        Progress (the episode's step on ``biped/status``) goes out in both modes: the
        deadlines of `evolve` and `deploy` count from the last progress they heard of.
        """
        if not self.active or self.pending_obs is None:
            return
        waiting_on = (self.episode_id, self.pending_obs.step)
        if waiting_on != self._waiting_on:   # progress since the last tick: nothing lost
            self._waiting_on, self._resends = waiting_on, 0
            self.guard.publish_status({"episode_id": self.episode_id,
                                       "step": self.pending_obs.step})
            return
        if self.mode != "lockstep":   # realtime steps on its timer: nothing to re-send
            return
        self._resends += 1
        self._publish_observation(self.pending_obs)
        if self._resends == RESENDS_BEFORE_WARNING:
            self.get_logger().warning(
                f"episode {self.episode_id} has waited at step {self.pending_obs.step} for "
                f"{self._resends} re-sends of its observation: is a brain answering on "
                f"{self.pub_inputs.topic_name} -> {self.sub_targets.topic_name}?")

    # ---------------------------------------------------------------- publishing

    def _publish_observation(self, obs) -> None:
        self.pending_obs = obs
        prefix = LOCKSTEP_TAG_PREFIX if self.mode == "lockstep" else REALTIME_TAG_PREFIX
        self.pub_inputs.publish(ros_contract.lockstep_array(obs.inputs, self.episode_id, obs.step,
                                                            prefix, self.guard.secret))

    def _publish_telemetry(self, obs) -> None:
        stamp = _sim_stamp(obs.time)
        clock = Clock()
        clock.clock = stamp
        self.pub_clock.publish(clock)
        joints = JointState()
        joints.header.stamp = stamp
        joints.name = list(JOINT_NAMES)
        joints.position = [float(v) for v in obs.joint_angles]
        joints.velocity = [float(v) for v in obs.joint_velocities]
        joints.effort = [float(v) for v in obs.joint_torques]
        self.pub_joints.publish(joints)
        self.pub_feet.publish(ros_contract.tagged_array(obs.feet_x, "feet_x"))
        com = PointStamped()
        com.header.stamp = stamp
        com.header.frame_id = self.get_parameter("frame_id").value
        com.point.x, com.point.y, com.point.z = (float(v) for v in obs.com)
        self.pub_com.publish(com)

    # ------------------------------------------------------------------ markers

    def _declare_marker_parameters(self) -> None:
        self.declare_parameter("markers.rate_hz", 30.0, ParameterDescriptor(
            description="publish the skeleton on biped/markers (MarkerArray, one CUBE per body) "
                        "at this rate of sim time: every round(control_hz / rate_hz) control "
                        "steps (0.0: never)",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0,
                                                     step=0.0)]))
        self.declare_parameter("markers.in_lockstep", False, ParameterDescriptor(
            description="publish markers in lockstep mode too (realtime always does when "
                        "markers.rate_hz > 0); off by default: evolution needs no viewer"))

    def _read_marker_settings(self) -> None:
        wanted = (self.mode == "realtime"
                  or bool(self.get_parameter("markers.in_lockstep").value))
        self.marker_rate_hz = float(self.get_parameter("markers.rate_hz").value) if wanted else 0.0

    def _publish_markers(self, obs) -> None:
        # Per step, as control_hz may change at a reset.
        every = marker_every(self.marker_rate_hz, self.sections["sim"].control_hz)
        if not every or obs.step % every:
            return
        self.pub_markers.publish(marker_array(body_boxes(self.runner.skeleton),
                                              _sim_stamp(obs.time),
                                              self.get_parameter("frame_id").value))


def marker_array(boxes, stamp: Time, frame_id: str) -> MarkerArray:
    """One CUBE marker per body box, ids = BODY_NAMES order, namespace 'biped'."""
    markers = MarkerArray()
    for index, box in enumerate(boxes):
        marker = Marker(ns="biped", id=index, type=Marker.CUBE, action=Marker.ADD,
                        frame_locked=False)
        marker.header.stamp, marker.header.frame_id = stamp, frame_id
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = box.position
        (marker.pose.orientation.x, marker.pose.orientation.y, marker.pose.orientation.z,
         marker.pose.orientation.w) = box.orientation
        marker.scale.x, marker.scale.y, marker.scale.z = box.size
        marker.color.r, marker.color.g, marker.color.b, marker.color.a = box.color
        markers.markers.append(marker)
    return markers


def _sim_stamp(seconds: float) -> Time:
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def main(args=None) -> int:
    return ros_contract.run_nodes(SimNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
