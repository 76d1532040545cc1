"""Episodes: reset to the standing pose, step with 11 target angles, terminate, score.

Fitness is the paper's: max(max(L_x, R_x), eps), with L_x and R_x the x of the
left and right foot relative to where they started.  Termination rules (each
switchable in EpisodeConfig), checked after every control step in this order:
fall, both_feet_off, feet_behind, then the step budget (max_steps).  Targets are
checked before the step: NaN/inf/wrong length -> "invalid_targets"; outside the
joint limits -> "target_out_of_limits" when that rule is on, else clipped.

Worlds that are a little different (evolution over several of them,
``evolution_manager.worlds``, and the validity report): ``sim.action_delay_steps``
applies each step's targets that many steps late (the standing pose first),
``sim.late_target_share`` has a seeded random share of steps act on the previous
step's targets (the realtime mode's late answers), and
``episode.start_velocity_noise`` starts every episode with a small seeded push of
the joints.  Every result also reports the muscles' positive mechanical work (J,
summed over every physics substep) and the body weight, for the cost of transport,
how many substeps touched the ground and how many of those sank deeper than
``skeleton.DEEP_CONTACT_M`` (hard landings: the validity report's penetration limit),
in how many substeps the ground carried at most ``skeleton.FLIGHT_LOAD_SHARE`` of the
body's weight (flight: the report's measure), the share of the joint power above 30 Hz
(chatter: ``joint_power``, the report's measure), and a behaviour record for novelty
search: once a second the centre of mass relative to the start and each foot's share
of that second on the ground (``BEHAVIOUR_FRAME``).
"""

from __future__ import annotations

import collections
import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from biped_sim.config import EpisodeConfig, InputsConfig, SimConfig
from biped_sim.joint_power import high_frequency_share
from biped_sim.model import SkeletonModel
from biped_sim.muscles import make_muscles
from biped_sim.skeleton import GRAVITY, Skeleton
from msg_config.interface import BODY_NAMES, FLAG_CONTACT, FLAG_NO_CONTACT, NUM_JOINTS

TERMINATION_REASONS = ("max_steps", "both_feet_off", "feet_behind", "target_out_of_limits",
                       "fall", "stalled", "invalid_targets")
# Targets this close outside a limit still count as inside (float round trips).
LIMIT_TOLERANCE = 1e-9
# The behaviour record (novelty search): one frame per this many seconds of sim time.
BEHAVIOUR_FRAME_S = 1.0
BEHAVIOUR_FRAME = ("com_x", "com_z", "left_contact_share", "right_contact_share")


@dataclass(slots=True)   # not frozen: a frozen __init__ costs microseconds every step
class Observation:
    """Sensors after a control step (numpy float64 arrays, JOINT_NAMES / BODY_NAMES order)."""

    step: int
    time: float
    flags: np.ndarray            # (2,) +1 touching the ground, -1 not: left, right foot
    inputs: np.ndarray           # flags followed by the configured extras (network input)
    joint_angles: np.ndarray     # (11,) rad
    joint_velocities: np.ndarray  # (11,) rad/s
    joint_torques: np.ndarray    # (11,) N m, muscle torques of the last substep
    body_positions: np.ndarray   # (12, 3) m, centre of mass of each body
    com: np.ndarray              # (3,) whole-body centre of mass
    torso_pitch: float           # rad, positive = leaning forward
    feet_x: np.ndarray           # (2,) L_x, R_x relative to the start (m)


@dataclass(frozen=True)
class EpisodeResult:
    fitness: float    # max(max(L_x, R_x), eps)
    steps: int        # control steps taken
    reason: str       # one of TERMINATION_REASONS
    left_x: float     # L_x at the end (m)
    right_x: float    # R_x at the end (m)
    distance: float   # centre-of-mass x travelled (m)
    sim_time: float   # s
    gait_steps: int = 0             # alternating touchdowns (left, right, left, ...)
    mean_step_length: float = 0.0   # mean forward distance between them (m)
    positive_work: float = 0.0      # J: the muscles' positive mechanical work, every substep
    body_weight: float = 0.0        # N: m g (cost of transport = positive_work / (m g d))
    flight_steps: int = 0           # control steps with both foot flags -1 (neither foot down)
    touching_substeps: int = 0      # physics substeps with a body in the ground
    deep_contact_substeps: int = 0  # ... deeper than skeleton.DEEP_CONTACT_M (5 mm)
    substeps: int = 0               # physics substeps taken
    # ... with the ground carrying at most skeleton.FLIGHT_LOAD_SHARE of the body's weight
    # (the validity report's flight)
    unloaded_substeps: int = 0
    # share of the joint-power variance above 30 Hz, every substep (joint_power: chatter)
    high_frequency_share: float = 0.0
    # One frame (BEHAVIOUR_FRAME) per second, flat, the last frame over the last part second:
    # the centre of mass's x and z relative to the start (m), and each foot's share of the
    # frame's steps on the ground.
    behaviour: tuple = ()

    def to_dict(self) -> dict:
        """Give the result as JSON-ready data (the behaviour as a list, as JSON reads it)."""
        data = dataclasses.asdict(self)
        data["behaviour"] = list(self.behaviour)
        return data


class GaitCounter:
    """Counts alternating steps: a touchdown (flag -1 -> +1) of the other foot than last.

    A step's length is how far forward the new touchdown lands from the previous
    one; the same foot landing twice (a hop) is not a step, and neither is a
    touchdown less than ``min_length`` ahead (shuffling, contact chatter).
    """

    def __init__(self, flags: np.ndarray, min_length: float = 0.0):
        self.min_length = min_length
        self.previous = flags.copy()
        self.last_foot: int | None = None
        self.last_x = 0.0
        self.steps = 0
        self.total_length = 0.0

    def update(self, flags: np.ndarray, feet_x: np.ndarray) -> None:
        for foot in (0, 1):
            if flags[foot] > 0 > self.previous[foot]:
                x = float(feet_x[foot])
                if self.last_foot is None or foot == self.last_foot:
                    self.last_foot, self.last_x = foot, x
                elif x - self.last_x >= self.min_length:
                    self.steps += 1
                    self.total_length += x - self.last_x
                    self.last_foot, self.last_x = foot, x
        self.previous = flags.copy()

    def mean_length(self) -> float:
        return self.total_length / self.steps if self.steps else 0.0


def weighted_sum(weights: list[float], rows: list[list[float]]) -> list[float]:
    """sum_i w_i * row_i, coordinate by coordinate, in body order.

    Plain float arithmetic in a fixed order, never a BLAS product, whose last bits
    depend on the CPU's vector kernels (the centre of mass is the fitness of the
    gait presets and an input of some).
    """
    total = [0.0] * len(rows[0])
    for weight, row in zip(weights, rows):
        for k, value in enumerate(row):
            total[k] += weight * value
    return total


class EpisodeRunner:
    """One world and its episodes; reset() restores a saved state (no rebuild)."""

    def __init__(self, sim: SimConfig | None = None, episode: EpisodeConfig | None = None,
                 inputs: InputsConfig | None = None, model: SkeletonModel | None = None):
        self.sim = sim or SimConfig()
        self.episode = episode or EpisodeConfig()
        self.inputs = inputs or InputsConfig()
        self.skeleton = Skeleton(self.sim, model)
        m = self.skeleton.model
        self.muscles = make_muscles(self.sim.muscle_model, m, self.skeleton.dt)
        self.joint_lower = m.joint_lower.copy()
        self.joint_upper = m.joint_upper.copy()
        self.standing_pose = m.standing_pose.copy()
        self.input_names = self.inputs.names()
        self.control_dt = 1.0 / self.sim.control_hz
        self._masses = [float(v) for v in m.mass / math.fsum(m.mass)]
        self._feet = [BODY_NAMES.index("left_foot"), BODY_NAMES.index("right_foot")]
        link = self.skeleton.link_of
        self._foot_links = (link["left_foot"], link["right_foot"])
        self._fall_links = frozenset(link[b] for b in self.episode.fall.bodies)
        # foot_sensing load: the normal force (N) above which a foot is loaded.
        self._load_floor = (self.sim.foot_load_threshold * self.skeleton.total_mass * GRAVITY
                            if self.sim.foot_sensing == "load" else None)
        self._need_velocity = "com_x_velocity" in self.inputs.extra
        # Measurement hook (evolution_manager.validate): observer(skeleton, torque) after
        # every physics substep; None (the default) costs one test per substep.
        self.substep_observer = None
        self.reset()

    # ---------------------------------------------------------------- episode API
    def reset(self) -> Observation:
        self.skeleton.restore()
        if self.episode.start_velocity_noise > 0.0:
            self.skeleton.push(self._start_push())
        self.muscles.reset()
        # sim.action_delay_steps: the targets given wait here; the standing pose acts first.
        self._delayed = collections.deque([self.standing_pose] * self.sim.action_delay_steps)
        # sim.late_target_share: the same draws every episode (a pure function of the genome).
        self._late = (np.random.default_rng(self.sim.late_target_seed)
                      if self.sim.late_target_share > 0.0 else None)
        self._acting = self.standing_pose   # what acted last (the realtime mode's first tick)
        self.step_count = 0
        self.done = False
        self.reason: str | None = None
        self._airborne = 0
        self._flight_steps = 0
        self._start_feet_x = None
        self._start_com_x = None
        self.observation = self._observe()
        self._start_com_z = float(self.observation.com[2])
        self._frame_steps = max(1, round(self.sim.control_hz * BEHAVIOUR_FRAME_S))
        self._frames: list[float] = []
        self._frame_on = [0, 0]
        self._com_x_history = collections.deque([self._start_com_x],
                                                maxlen=self.episode.stalled.window_steps + 1)
        self._gait = GaitCounter(self.observation.flags, self.episode.min_step_length)
        return self.observation

    def step(self, targets) -> Observation:
        """One control step toward ``targets`` (11 angles, rad, JOINT_NAMES order)."""
        if self.done:
            raise RuntimeError(f"episode is over ({self.reason}); call reset()")
        targets = self._checked_targets(targets)
        if targets is None:
            return self.observation
        if self._delayed:
            self._delayed.append(targets)
            targets = self._delayed.popleft()
        if self._late is not None:
            if self._late.random() < self.sim.late_target_share:
                targets = self._acting   # its answer came after the tick: the last one acts
            self._acting = targets
        self.skeleton.step(self.muscles, targets, self.substep_observer)
        self.step_count += 1
        self.observation = self._observe()
        self._gait.update(self.observation.flags, self.observation.feet_x)
        self._flight_steps += bool((self.observation.flags < 0).all())
        self._record_frame()
        self._check_termination()
        return self.observation

    def run(self, controller) -> EpisodeResult:
        """Reset, then ``controller(obs) -> targets`` every step until the episode ends."""
        obs = self.reset()
        if callable(getattr(controller, "reset", None)):
            controller.reset()
        while not self.done:
            obs = self.step(controller(obs))
        return self.result()

    def result(self) -> EpisodeResult:
        left_x, right_x = (float(v) for v in self.observation.feet_x)
        return EpisodeResult(
            fitness=max(max(left_x, right_x), self.episode.fitness_eps),
            steps=self.step_count, reason=self.reason or "", left_x=left_x, right_x=right_x,
            distance=float(self.observation.com[0] - self._start_com_x),
            sim_time=self.step_count * self.control_dt, gait_steps=self._gait.steps,
            mean_step_length=self._gait.mean_length(),
            positive_work=float(self.skeleton.positive_work),
            body_weight=self.skeleton.total_mass * GRAVITY, flight_steps=self._flight_steps,
            touching_substeps=self.skeleton.touching_substeps,
            deep_contact_substeps=self.skeleton.deep_substeps,
            substeps=self.step_count * self.skeleton.substeps,
            unloaded_substeps=self.skeleton.unloaded_substeps,
            high_frequency_share=high_frequency_share(self.skeleton.power_log.powers(),
                                                      self.skeleton.dt)[0],
            behaviour=tuple(self._frames))

    def close(self) -> None:
        self.skeleton.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---------------------------------------------------------------- internals
    def _start_push(self) -> np.ndarray:
        """Draw the joint velocities of episode.start_velocity_noise (one draw per seed)."""
        rng = np.random.default_rng(self.episode.start_noise_seed)
        return rng.normal(0.0, self.episode.start_velocity_noise, NUM_JOINTS)

    def _end(self, reason: str) -> None:
        self.done, self.reason = True, reason
        in_frame = self.step_count % self._frame_steps
        if in_frame or not self._frames:   # the part second since the last frame
            self._close_frame(max(in_frame, 1))

    def _record_frame(self) -> None:
        flags = self.observation.flags
        self._frame_on[0] += flags[0] > 0
        self._frame_on[1] += flags[1] > 0
        if self.step_count % self._frame_steps == 0:
            self._close_frame(self._frame_steps)

    def _close_frame(self, steps: int) -> None:
        if self.step_count == 0:   # ended before a step: the standing pose's contacts
            self._frame_on = [int(f > 0) for f in self.observation.flags]
        com = self.observation.com
        self._frames.extend((float(com[0]) - self._start_com_x,
                             float(com[2]) - self._start_com_z,
                             int(self._frame_on[0]) / steps, int(self._frame_on[1]) / steps))
        self._frame_on = [0, 0]

    def _checked_targets(self, targets) -> np.ndarray | None:
        """Validate (and, with the limit rule off, clip) the targets; None if it ended."""
        try:
            values = np.asarray(targets, dtype=np.float64)
        except (TypeError, ValueError):
            values = None
        if values is None or values.shape != (NUM_JOINTS,):
            self._end("invalid_targets")
            return None
        # np.minimum/np.maximum: np.clip costs 2.6 us at this size.  NaN != NaN, so
        # the fast path only takes finite targets inside the limits.
        clipped = np.minimum(np.maximum(values, self.joint_lower), self.joint_upper)
        if (clipped == values).all():
            return values
        if not np.isfinite(values).all():
            self._end("invalid_targets")
            return None
        outside = (np.abs(clipped - values) > LIMIT_TOLERANCE).any()
        if outside and self.episode.target_out_of_limits.enabled:
            self._end("target_out_of_limits")
            return None
        return clipped

    def _observe(self) -> Observation:
        sk = self.skeleton
        contacts, loads = sk.ground_contacts(with_loads=self._load_floor is not None)
        positions, velocities = sk.link_states(self._need_velocity)
        com = np.array(weighted_sum(self._masses, positions.tolist()))
        if self._start_feet_x is None:
            self._start_feet_x = positions[self._feet, 0].copy()
            self._start_com_x = float(com[0])
        flags = self._foot_flags(contacts, loads)
        self._fallen = not self._fall_links.isdisjoint(contacts)
        inputs = flags
        if self.inputs.extra:
            inputs = self._extra_inputs(flags, com, velocities)
        return Observation(
            step=self.step_count, time=self.step_count * self.control_dt, flags=flags,
            inputs=inputs, joint_angles=sk.q, joint_velocities=sk.qd,
            joint_torques=self.muscles.torque, body_positions=positions, com=com,
            torso_pitch=float(sk.root_q[2]), feet_x=positions[self._feet, 0] - self._start_feet_x)

    def _foot_flags(self, contacts: set[int], loads: dict | None) -> np.ndarray:
        """+1 for a foot that touches (foot_sensing contact) or is loaded (load), else -1.

        At step 0 no physics step has run, so Bullet has computed no contact force yet:
        the reset pose stands on both soles, and the load sensor reads the contacts.
        """
        if loads is None or self.step_count == 0:
            on = [link in contacts for link in self._foot_links]
        else:
            on = [loads.get(link, 0.0) > self._load_floor for link in self._foot_links]
        return np.array([FLAG_CONTACT if v else FLAG_NO_CONTACT for v in on])

    def _extra_inputs(self, flags, com, velocities) -> np.ndarray:
        sk = self.skeleton
        values = {"torso_pitch": sk.root_q[2], "torso_pitch_velocity": sk.root_qd[2],
                  "com_height": com[2], "joint_angles": sk.q, "joint_velocities": sk.qd}
        if self._need_velocity:
            values["com_x_velocity"] = weighted_sum(self._masses, velocities[:, :1].tolist())[0]
        return np.concatenate([flags] + [np.atleast_1d(values[n]) for n in self.inputs.extra])

    def _check_termination(self) -> None:
        rules, obs = self.episode, self.observation
        self._airborne = self._airborne + 1 if (obs.flags < 0).all() else 0
        if rules.fall.enabled and self._fallen:
            self._end("fall")
        elif rules.both_feet_off.enabled and self._airborne > rules.both_feet_off.grace_steps:
            self._end("both_feet_off")
        elif (rules.feet_behind.enabled and self.step_count > rules.feet_behind.warmup_steps
              and (obs.feet_x < 0).all()):
            self._end("feet_behind")
        elif rules.stalled.enabled and self._stalled(obs):
            self._end("stalled")
        elif self.step_count >= rules.max_steps:
            self._end("max_steps")

    def _stalled(self, obs) -> bool:
        history = self._com_x_history
        history.append(float(obs.com[0]))
        full = len(history) == history.maxlen
        return full and history[-1] - history[0] < self.episode.stalled.min_progress
