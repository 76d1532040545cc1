"""Configuration sections of the simulator: SimConfig, EpisodeConfig, InputsConfig.

Each is a frozen dataclass built with :func:`msg_config.config.from_mapping`, so a
YAML typo fails at load with a ConfigError naming the file and key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from msg_config.config import ConfigError, setting
from msg_config.interface import BODY_NAMES, NUM_JOINTS

# Extra network inputs (after the two foot flags) and how many values each adds.
EXTRA_INPUTS: dict[str, int] = {
    "torso_pitch": 1,            # rad, positive = leaning forward
    "torso_pitch_velocity": 1,   # rad/s
    "com_x_velocity": 1,         # m/s, whole-body centre of mass
    "com_height": 1,             # m above the ground
    "joint_angles": NUM_JOINTS,  # rad, JOINT_NAMES order
    "joint_velocities": NUM_JOINTS,  # rad/s, JOINT_NAMES order
}

# btMultiBody's default link damping (physics_v1) is the single-precision literal 0.04f:
# in the double-precision engine it is 0.03999999910593033, and 0.04 moves the last bits.
BULLET_DAMPING = 0.03999999910593033


@dataclass(frozen=True)
class EngineConfig:
    """Every Bullet setting that shapes the motion, stated (pybullet 3.2.7).

    The defaults are physics v2's; evolution_manager/config/physics_v1.yaml states
    the values that reproduce the first physics model (Bullet's own defaults) bit for
    bit.  docs/physics.md ("Engine settings") says what each one does and why.
    """

    max_joint_velocity: float = setting(
        1000.0, exclusive_minimum=0.0,
        doc="Bullet's clamp of every joint coordinate velocity (rad/s, m/s for the root "
            "slides): btMultiBody::m_maxCoordinateVelocity, set with changeDynamics("
            "maxJointVelocity) on every link; far above any muscle's speed (at most 19 "
            "rad/s), so the muscle's own torque-velocity limit binds first (physics_v1: "
            "Bullet's 100)")
    linear_damping: float = setting(
        0.0, minimum=0.0,
        doc="Bullet's linear drag of every link; 0: none (physics_v1: btMultiBody's "
            "default, the float 0.04f, some 16 times air drag at walking speed)")
    angular_damping: float = setting(
        0.0, minimum=0.0,
        doc="Bullet's angular drag of every link; 0: none (physics_v1: the float 0.04f)")
    joint_damping: float = setting(
        0.0, minimum=0.0, doc="viscous damping of every muscle joint (N m s/rad; URDF default 0)")
    link_friction: float = setting(
        1.0, minimum=0.0, doc="lateral friction of every body; the contact's is its product "
                              "with ground_friction")
    rolling_friction: float = setting(0.0, minimum=0.0,
                                      doc="rolling friction of the ground and every body")
    spinning_friction: float = setting(0.0, minimum=0.0,
                                       doc="spinning friction of the ground and every body")
    restitution: float = setting(0.0, minimum=0.0, maximum=1.0,
                                 doc="restitution (bounce) of the ground and every body")
    contact_stiffness: float | None = setting(
        None, exclusive_minimum=0.0,
        doc="contact spring (N/m) on every body and the ground; null: rigid contacts "
            "corrected by contact_erp (set it together with contact_damping)")
    contact_damping: float | None = setting(
        None, minimum=0.0, doc="contact damper (N s/m), with contact_stiffness; null: none")
    contact_erp: float = setting(0.08, minimum=0.0, maximum=1.0,
                                 doc="share of a contact's penetration corrected per step "
                                     "(contactERP; PyBullet's default 0.08)")
    friction_erp: float = setting(0.2, minimum=0.0, maximum=1.0,
                                  doc="error reduction of the friction constraints (frictionERP)")
    joint_erp: float = setting(0.2, minimum=0.0, maximum=1.0,
                               doc="error reduction of joint limits and other non-contact "
                                   "constraints (erp)")
    global_cfm: float = setting(0.0, minimum=0.0,
                                doc="constraint force mixing of every constraint (globalCFM)")
    split_impulse: bool = setting(
        True, doc="solve the position correction of contacts deeper than "
                  "split_impulse_penetration_threshold apart from the velocities "
                  "(useSplitImpulse)")
    split_impulse_penetration_threshold: float = setting(
        -0.04, maximum=0.0, doc="penetration (m, negative) past which split_impulse applies")
    contact_breaking_threshold: float = setting(
        0.02, exclusive_minimum=0.0,
        doc="contact points farther apart than this (m) are dropped; one value for the whole "
            "process in Bullet (gContactBreakingThreshold)")
    contact_slop: float = setting(1e-5, minimum=0.0,
                                  doc="penetration (m) left uncorrected (contactSlop)")
    restitution_velocity_threshold: float = setting(
        0.2, minimum=0.0, doc="impacts slower than this (m/s) do not bounce")
    warm_starting_factor: float = setting(
        0.1, minimum=0.0, maximum=1.0,
        doc="share of the last step's impulses the solver starts from (warmStartingFactor)")
    solver_residual_threshold: float = setting(
        1e-7, minimum=0.0, doc="the solver stops early below this residual")
    cone_friction: bool = setting(
        True, doc="implicit friction cone (true) or a pyramid of two axes (enableConeFriction)")
    non_contact_inner_iterations: int = setting(
        1, minimum=1, doc="inner solver iterations of joint constraints "
                          "(numNonContactInnerIterations)")

    def validate(self, source: str, prefix: str) -> None:
        """Require contact_stiffness and contact_damping to be set together."""
        if (self.contact_stiffness is None) != (self.contact_damping is None):
            key = f"{prefix}.contact_damping" if prefix else "contact_damping"
            raise ConfigError(source, key, "set together with contact_stiffness (both or "
                              "neither)", self.contact_damping)


@dataclass(frozen=True)
class SimConfig:
    physics_hz: int = setting(960, doc="physics substep rate (Hz; 960 from the convergence "
                              "study, docs/physics.md; physics_v1: 240)", minimum=1)
    control_hz: int = setting(60, doc="control (sensor/target) rate (Hz); physics_hz must be "
                              "a multiple of it", minimum=1)
    solver_iterations: int = setting(20, doc="PyBullet constraint solver iterations (chosen by "
                                     "measurement, see docs/physics.md)", minimum=1)
    ground_friction: float = setting(0.8, doc="Coulomb friction of the ground; links have "
                                     "friction 1 and PyBullet multiplies the two", minimum=0.0)
    self_collision: bool = setting(True, doc="limbs collide within their own layer (never left "
                                   "with right, never with the torso layer)")
    model_file: str | None = setting(None, doc="skeleton YAML (null: the packaged model.yaml)")
    stature: float | None = setting(None, doc="body height override, m", exclusive_minimum=0.0)
    body_mass: float | None = setting(None, doc="body mass override, kg", exclusive_minimum=0.0)
    muscle_model: str = setting(
        "hill", choices=("pid_v1", "hill"),
        doc="pid_v1: the paper's PID torque, clamped to a symmetric strength; hill: the same "
            "PID as a servo whose command drives per-direction muscles with activation "
            "dynamics, a torque-velocity relation and passive limit torques (docs/physics.md)")
    muscle_strength_scale: float = setting(1.0, doc="multiplies every muscle's torque limit "
                                           "(0 = all muscles off)", minimum=0.0)
    contact_sensing: str = setting(
        "control_step", choices=("last_substep", "control_step"),
        doc="what a contact flag (and the fall rule) sees: the contacts after the control "
            "step's last physics substep, or any contact during any of its substeps (a touch "
            "sensor that integrates over the control period: no -1 when a foot bounces "
            "off the ground for one substep); with foot_sensing load, the last substep's "
            "foot force or its mean over the control step")
    foot_sensing: str = setting(
        "load", choices=("contact", "load"),
        doc="what makes a foot flag +1: contact, any contact point with the ground (within "
            "Bullet's margin, loaded or not); load, the foot's normal ground force above "
            "foot_load_threshold body weights (a force sensor), read as contact_sensing says")
    foot_load_threshold: float = setting(
        0.05, exclusive_minimum=0.0, maximum=1.0,
        doc="foot_sensing load: the share of body weight above which a foot is loaded")
    action_delay_steps: int = setting(
        0, minimum=0, maximum=10,
        doc="targets act this many control steps after they are given (the standing pose "
            "until then): the latency of a real controller; 0 = none")
    late_target_share: float = setting(
        0.0, minimum=0.0, maximum=0.5,
        doc="the share of control steps, drawn at random, that act on the previous step's "
            "targets instead of their own: the realtime mode's late answers (an answer that "
            "comes after the next tick is overtaken by the one after it); 0 = none")
    late_target_seed: int = setting(
        0, minimum=0, doc="seed of the late_target_share draws (the same steps every episode)")
    engine: EngineConfig = setting(
        default_factory=EngineConfig,
        doc="the Bullet settings that shape the motion, each stated (docs/physics.md)")

    def validate(self, source: str, prefix: str) -> None:
        if self.physics_hz % self.control_hz:
            key = f"{prefix}.physics_hz" if prefix else "physics_hz"
            raise ConfigError(source, key, f"a multiple of control_hz ({self.control_hz})",
                              self.physics_hz)

    @property
    def substeps(self) -> int:
        return self.physics_hz // self.control_hz


@dataclass(frozen=True)
class BothFeetOffRule:
    enabled: bool = setting(True, doc="end when neither foot touches the ground (paper rule 1)")
    grace_steps: int = setting(0, doc="consecutive airborne control steps allowed before it "
                               "ends", minimum=0)


@dataclass(frozen=True)
class FeetBehindRule:
    enabled: bool = setting(True, doc="end when both L_x and R_x are negative (paper rule 2)")
    warmup_steps: int = setting(0, doc="control steps before the rule applies", minimum=0)


@dataclass(frozen=True)
class TargetLimitsRule:
    enabled: bool = setting(True, doc="end when a target angle is outside its joint limits "
                            "(paper rule 3); when disabled, targets are clipped")


@dataclass(frozen=True)
class FallRule:
    enabled: bool = setting(True, doc="end when one of `bodies` touches the ground")
    bodies: tuple[str, ...] = setting(("head", "torso"),
                                      doc="bodies whose ground contact is a fall")

    def validate(self, source: str, prefix: str) -> None:
        for i, name in enumerate(self.bodies):
            if name not in BODY_NAMES:
                raise ConfigError(source, f"{prefix}.bodies[{i}]", f"one of {list(BODY_NAMES)}",
                                  name)


@dataclass(frozen=True)
class StalledRule:
    enabled: bool = setting(False, doc="end when the centre of mass has moved forward less "
                            "than min_progress over the last window_steps (beyond the paper: "
                            "standing still for the rest of a long episode teaches nothing "
                            "and costs the most CPU)")
    window_steps: int = setting(600, minimum=1, doc="control steps looked back (600 = 10 s)")
    min_progress: float = setting(0.5, minimum=0.0, doc="metres forward the window must hold")


@dataclass(frozen=True)
class EpisodeConfig:
    max_steps: int = setting(10000, doc="control steps per episode (10,000 at 60 Hz = 166.7 s)",
                             minimum=1)
    fitness_eps: float = setting(1e-6, doc="fitness floor: max(max(L_x, R_x), eps)",
                                 exclusive_minimum=0.0)
    both_feet_off: BothFeetOffRule = setting(default_factory=BothFeetOffRule,
                                             doc="termination rule")
    feet_behind: FeetBehindRule = setting(default_factory=FeetBehindRule, doc="termination rule")
    target_out_of_limits: TargetLimitsRule = setting(default_factory=TargetLimitsRule,
                                                     doc="termination rule")
    fall: FallRule = setting(default_factory=FallRule, doc="termination rule")
    stalled: StalledRule = setting(default_factory=StalledRule, doc="termination rule")
    min_step_length: float = setting(
        0.1, minimum=0.0, doc="a touchdown counts as a step (gait statistics, the 'gait' "
                              "fitness) only if it lands this far (m) ahead of the other "
                              "foot's last touchdown: shuffling and foot chatter are no steps")
    start_velocity_noise: float = setting(
        0.0, minimum=0.0, maximum=5.0,
        doc="a small push at every reset: random joint velocities (rad/s, standard "
            "deviation) added to the standing pose, the same at every reset of a world "
            "(seeded by start_noise_seed); 0 = the exact standing pose")
    start_noise_seed: int = setting(0, minimum=0,
                                    doc="seed of start_velocity_noise (one push per seed)")

    def only_rules(self, *names: str) -> "EpisodeConfig":
        """Return a copy with every early-termination rule off except ``names``."""
        changes = {}
        for rule in RULE_NAMES:
            if rule not in names:
                changes[rule] = dataclasses.replace(getattr(self, rule), enabled=False)
        return dataclasses.replace(self, **changes)


RULE_NAMES = ("both_feet_off", "feet_behind", "target_out_of_limits", "fall", "stalled")


@dataclass(frozen=True)
class InputsConfig:
    extra: list[str] = setting(default_factory=list,
                               doc="sensor values appended to the two foot flags, "
                                   f"from {list(EXTRA_INPUTS)}")

    def validate(self, source: str, prefix: str) -> None:
        for i, name in enumerate(self.extra):
            if name not in EXTRA_INPUTS:
                key = f"{prefix}.extra[{i}]" if prefix else f"extra[{i}]"
                raise ConfigError(source, key, f"one of {list(EXTRA_INPUTS)}", name)

    def names(self) -> tuple[str, ...]:
        """Names of every input value in order, e.g. ("left_foot", "right_foot", "torso_pitch").

        Per-joint extras expand to one name per joint: "joint_angles:neck", ...
        """
        from msg_config.interface import FOOT_FLAG_NAMES, JOINT_NAMES
        names = list(FOOT_FLAG_NAMES)
        for extra in self.extra:
            if EXTRA_INPUTS[extra] == 1:
                names.append(extra)
            else:
                names.extend(f"{extra}:{j}" for j in JOINT_NAMES)
        return tuple(names)

    @classmethod
    def from_input_names(cls, names) -> "InputsConfig":
        """Build the InputsConfig whose ``names()`` are ``names`` (e.g. a genome's metadata)."""
        extra = []
        for name in list(names)[2:]:
            base = name.split(":", 1)[0]
            if not extra or extra[-1] != base or EXTRA_INPUTS.get(base, 1) == 1:
                extra.append(base)
        config = cls(extra=extra)
        config.validate("<input names>", "extra")
        return config
