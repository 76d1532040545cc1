"""The skeleton's numbers: anthropometry, joint limits and muscles, from model.yaml.

The YAML holds fractions of stature and body mass (Winter/Dempster table) so a
:class:`SkeletonModel` can be built for any body size.  Loading validates every
key and value and raises :class:`msg_config.config.ConfigError` naming the file,
the key and what was expected.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from msg_config.config import ConfigError, from_mapping, load_yaml_file, setting
from msg_config.interface import BODY_NAMES, JOINT_NAMES

DEFAULT_MODEL_FILE = Path(__file__).with_name("model.yaml")

# Segment kind of each body (left and right limbs share one YAML entry).
BODY_SEGMENT = {name: name.split("_", 1)[1] if name.startswith(("left_", "right_")) else name
                for name in BODY_NAMES}
# Joint kind of each joint.
JOINT_KIND = {name: name.split("_", 1)[1] if name.startswith(("left_", "right_")) else name
              for name in JOINT_NAMES}
# Parent body and child body of each joint.
JOINT_BODIES = {
    "neck": ("torso", "head"),
    "left_shoulder": ("torso", "left_upper_arm"), "left_elbow": ("left_upper_arm", "left_forearm"),
    "right_shoulder": ("torso", "right_upper_arm"),
    "right_elbow": ("right_upper_arm", "right_forearm"),
    "left_hip": ("torso", "left_thigh"), "left_knee": ("left_thigh", "left_shank"),
    "left_ankle": ("left_shank", "left_foot"),
    "right_hip": ("torso", "right_thigh"), "right_knee": ("right_thigh", "right_shank"),
    "right_ankle": ("right_shank", "right_foot"),
}
# Sign of each joint axis along +y so that a positive angle is anatomical
# flexion.  A positive rotation about +y swings a hanging limb backwards (-x)
# and tips an upright one forwards, with the walker facing +x.
JOINT_AXIS_SIGN = {"neck": 1.0, "shoulder": -1.0, "elbow": -1.0, "hip": -1.0, "knee": 1.0,
                   "ankle": -1.0}


# ------------------------------------------------------------------ YAML sections

@dataclass(frozen=True)
class SegmentSpec:
    mass: float = setting(doc="fraction of body mass", exclusive_minimum=0.0, maximum=1.0)
    length: float = setting(doc="fraction of stature", exclusive_minimum=0.0, maximum=1.0)
    com: float = setting(doc="COM from the proximal joint, fraction of length", minimum=0.0,
                         maximum=1.0)
    depth: float = setting(doc="box depth (x; the foot's height), fraction of stature",
                           exclusive_minimum=0.0, maximum=1.0)
    width: float = setting(doc="box width (y), fraction of stature", exclusive_minimum=0.0,
                           maximum=1.0)


@dataclass(frozen=True)
class Segments:
    torso: SegmentSpec = setting(doc="trunk segment")
    head: SegmentSpec = setting(doc="head and neck segment")
    upper_arm: SegmentSpec = setting(doc="upper arm segment")
    forearm: SegmentSpec = setting(doc="forearm and hand segment")
    thigh: SegmentSpec = setting(doc="thigh segment")
    shank: SegmentSpec = setting(doc="shank segment")
    foot: SegmentSpec = setting(doc="foot segment")


@dataclass(frozen=True)
class JointSpec:
    lower: float = setting(doc="lower limit, degrees (negative = extension)", minimum=-180.0,
                           maximum=180.0)
    upper: float = setting(doc="upper limit, degrees (positive = flexion)", minimum=-180.0,
                           maximum=180.0)
    strength: float = setting(doc="muscle torque limit, N m", minimum=0.0)
    kp: float = setting(doc="proportional gain, N m/rad", minimum=0.0)
    ki: float = setting(doc="integral gain, N m/(rad s)", minimum=0.0)
    kd: float = setting(doc="derivative gain, N m s/rad", minimum=0.0)

    def validate(self, source: str, prefix: str) -> None:
        if self.lower > self.upper:
            raise ConfigError(source, f"{prefix}.lower",
                              f"a lower limit <= the upper limit ({self.upper})", self.lower)


@dataclass(frozen=True)
class Joints:
    neck: JointSpec = setting(doc="neck muscle")
    shoulder: JointSpec = setting(doc="shoulder muscles")
    elbow: JointSpec = setting(doc="elbow muscles")
    hip: JointSpec = setting(doc="hip muscles")
    knee: JointSpec = setting(doc="knee muscles")
    ankle: JointSpec = setting(doc="ankle muscles")


@dataclass(frozen=True)
class HillDirection:
    """One direction (flexion or extension) of a joint's muscle in the hill model."""

    peak: float = setting(doc="peak isometric torque of the reference body, N m", minimum=0.0)
    max_speed: float = setting(doc="shortening speed at which the torque falls to zero, rad/s",
                               exclusive_minimum=0.0)
    half_speed_torque: float = setting(
        doc="torque at half max_speed as a fraction of peak (sets the Hill curvature; "
            "below 0.5)", exclusive_minimum=0.0, maximum=0.5)

    def validate(self, source: str, prefix: str) -> None:
        """Require a concave Hill curve (half_speed_torque strictly below 0.5)."""
        if self.half_speed_torque >= 0.5:
            raise ConfigError(source, f"{prefix}.half_speed_torque", "a value < 0.5 (0.5 is a "
                              "straight line, no Hill curvature)", self.half_speed_torque)


@dataclass(frozen=True)
class PassiveLimits:
    """Double-exponential passive torque near the range-of-motion limits."""

    flexion_angle: float = setting(doc="angle where the flexion-side torque is flexion_torque, "
                                   "degrees", minimum=-180.0, maximum=180.0)
    flexion_torque: float = setting(doc="passive torque at flexion_angle, N m, "
                                    "pushing toward extension", minimum=0.0)
    flexion_stiffness: float = setting(doc="its exponential growth rate past that limit, 1/rad",
                                       minimum=0.0)
    extension_angle: float = setting(doc="angle where the extension-side torque is "
                                     "extension_torque, degrees", minimum=-180.0, maximum=180.0)
    extension_torque: float = setting(doc="passive torque at extension_angle, N m, "
                                      "pushing toward flexion", minimum=0.0)
    extension_stiffness: float = setting(doc="its exponential growth rate past that limit, "
                                         "1/rad", minimum=0.0)


@dataclass(frozen=True)
class HillJoint:
    flexion: HillDirection = setting(doc="flexor muscle group")
    extension: HillDirection = setting(doc="extensor muscle group")
    passive: PassiveLimits = setting(doc="passive (ligament and tissue) torque near the limits")


@dataclass(frozen=True)
class HillJoints:
    neck: HillJoint = setting(doc="neck muscles")
    shoulder: HillJoint = setting(doc="shoulder muscles")
    elbow: HillJoint = setting(doc="elbow muscles")
    hip: HillJoint = setting(doc="hip muscles")
    knee: HillJoint = setting(doc="knee muscles")
    ankle: HillJoint = setting(doc="ankle muscles")


@dataclass(frozen=True)
class ServoGains:
    """The hill model's servo gains of one joint kind where they differ from the PID's."""

    kp: float | None = setting(None, minimum=0.0, doc="N m/rad (null: the joint's kp)")
    ki: float | None = setting(None, minimum=0.0, doc="N m/(rad s) (null: the joint's ki)")
    kd: float | None = setting(None, minimum=0.0, doc="N m s/rad (null: the joint's kd)")


@dataclass(frozen=True)
class HillServo:
    neck: ServoGains = setting(default_factory=ServoGains, doc="neck servo gains")
    shoulder: ServoGains = setting(default_factory=ServoGains, doc="shoulder servo gains")
    elbow: ServoGains = setting(default_factory=ServoGains, doc="elbow servo gains")
    hip: ServoGains = setting(default_factory=ServoGains, doc="hip servo gains")
    knee: ServoGains = setting(default_factory=ServoGains, doc="knee servo gains")
    ankle: ServoGains = setting(default_factory=ServoGains, doc="ankle servo gains")


@dataclass(frozen=True)
class HillSpec:
    activation_time: float = setting(doc="activation time constant, s", exclusive_minimum=0.0)
    deactivation_time: float = setting(doc="deactivation time constant, s",
                                       exclusive_minimum=0.0)
    eccentric_plateau: float = setting(doc="torque of a fast lengthening muscle / peak",
                                       minimum=1.0)
    joints: HillJoints = setting(doc="per joint: both directions and the passive limits")
    servo: HillServo = setting(default_factory=HillServo,
                               doc="servo gains that differ from the joints' PID gains (the "
                                   "muscles' activation lag needs more damping: docs/physics.md)")


@dataclass(frozen=True)
class Pose:
    neck: float = setting(0.0, doc="degrees")
    shoulder: float = setting(0.0, doc="degrees")
    elbow: float = setting(0.0, doc="degrees")
    hip: float = setting(0.0, doc="degrees")
    knee: float = setting(0.0, doc="degrees")
    ankle: float = setting(0.0, doc="degrees")


@dataclass(frozen=True)
class BodySize:
    stature: float = setting(doc="m", exclusive_minimum=0.0)
    body_mass: float = setting(doc="kg", exclusive_minimum=0.0)


@dataclass(frozen=True)
class Layout:
    arm_y: float = setting(doc="sideways offset of the arm layers, fraction of stature",
                           minimum=0.0)
    leg_y: float = setting(doc="sideways offset of the leg layers, fraction of stature",
                           minimum=0.0)


@dataclass(frozen=True)
class ModelFile:
    format: str = setting(doc="file format tag", choices=("biped-model",))
    version: int = setting(doc="file format version", choices=(1,))
    stature: float = setting(doc="default stature, m", exclusive_minimum=0.0)
    body_mass: float = setting(doc="default body mass, kg", exclusive_minimum=0.0)
    reference: BodySize = setting(doc="body size the strengths and gains are given for")
    segments: Segments = setting(doc="segment anthropometry")
    ankle_from_heel: float = setting(doc="ankle position along the foot from the heel",
                                     minimum=0.0, maximum=1.0)
    layout: Layout = setting(doc="sideways layer offsets")
    joints: Joints = setting(doc="joint limits and muscles")
    integral_limit: float = setting(doc="integral torque clamp, fraction of strength",
                                    minimum=0.0, maximum=1.0)
    standing_pose: Pose = setting(default_factory=Pose, doc="reset pose, degrees")
    hill: HillSpec | None = setting(None, doc="muscle parameters of SimConfig.muscle_model "
                                    "'hill' (null: only pid_v1 can drive this model)")

    def validate(self, source: str, prefix: str) -> None:
        total = sum(getattr(self.segments, BODY_SEGMENT[b]).mass for b in BODY_NAMES)
        if abs(total - 1.0) > 0.02:
            raise ConfigError(source, "segments", "mass fractions summing to 1 (+-0.02) over "
                              "the 12 bodies", round(total, 4))
        for kind in JOINT_AXIS_SIGN:
            angle, spec = getattr(self.standing_pose, kind), getattr(self.joints, kind)
            if not spec.lower <= angle <= spec.upper:
                raise ConfigError(source, f"standing_pose.{kind}",
                                  f"an angle within [{spec.lower}, {spec.upper}]", angle)


# ------------------------------------------------------------------ resolved model

@dataclass(frozen=True)
class HillModel:
    """Hill muscle parameters for one body; arrays in JOINT_NAMES order (SI units)."""

    flexion_peak: np.ndarray        # N m
    extension_peak: np.ndarray      # N m
    flexion_speed: np.ndarray       # rad/s, maximum shortening speed
    extension_speed: np.ndarray     # rad/s
    flexion_half: np.ndarray        # torque at half speed / peak
    extension_half: np.ndarray
    passive_flexion_angle: np.ndarray       # rad
    passive_flexion_torque: np.ndarray      # N m at that angle
    passive_flexion_stiffness: np.ndarray   # 1/rad
    passive_extension_angle: np.ndarray     # rad
    passive_extension_torque: np.ndarray    # N m at that angle
    passive_extension_stiffness: np.ndarray  # 1/rad
    activation_time: float          # s
    deactivation_time: float        # s
    eccentric_plateau: float
    servo_kp: np.ndarray            # the servo's gains (the joints' PID gains unless overridden)
    servo_ki: np.ndarray
    servo_kd: np.ndarray


@dataclass(frozen=True)
class SkeletonModel:
    """Absolute sizes for one body; arrays in BODY_NAMES / JOINT_NAMES order (SI units)."""

    source: str
    stature: float
    body_mass: float
    mass: np.ndarray            # kg, per body
    length: np.ndarray          # m, per body (the foot: along x)
    com: np.ndarray             # COM from the proximal joint, fraction of length
    depth: np.ndarray           # m (the foot: its height)
    width: np.ndarray           # m
    joint_lower: np.ndarray     # rad
    joint_upper: np.ndarray     # rad
    strength: np.ndarray        # N m
    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    integral_limit: float
    standing_pose: np.ndarray   # rad
    ankle_from_heel: float
    arm_y: float                # m
    leg_y: float                # m
    hill: HillModel | None = None   # the hill muscle model's parameters, if the file has them

    def body(self, name: str) -> dict:
        i = BODY_NAMES.index(name)
        return {"mass": float(self.mass[i]), "length": float(self.length[i]),
                "com": float(self.com[i]), "depth": float(self.depth[i]),
                "width": float(self.width[i])}

    @property
    def hip_height(self) -> float:
        """Hip joint height above the ground in the standing pose with straight legs."""
        i = BODY_NAMES.index
        return float(self.depth[i("left_foot")] + self.length[i("left_shank")]
                     + self.length[i("left_thigh")])

    def with_strength_scale(self, scale: float) -> "SkeletonModel":
        """Return the same body with every muscle's strength multiplied by ``scale`` (0 = limp)."""
        scale = float(scale)
        hill = self.hill
        if hill is not None:
            hill = dataclasses.replace(hill, flexion_peak=hill.flexion_peak * scale,
                                       extension_peak=hill.extension_peak * scale)
        return dataclasses.replace(self, strength=self.strength * scale, hill=hill)


def load_model(path: str | Path | None = None, *, stature: float | None = None,
               body_mass: float | None = None) -> SkeletonModel:
    """Load and validate a model YAML (``None``: the packaged model.yaml)."""
    source = Path(path) if path is not None else DEFAULT_MODEL_FILE
    spec = from_mapping(ModelFile, load_yaml_file(source), source=str(source))
    for key, value in (("stature", stature), ("body_mass", body_mass)):
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value)
                                      and value > 0):
            raise ConfigError("<arguments>", key, "a positive number", value)
    return build_model(spec, str(source), stature or spec.stature, body_mass or spec.body_mass)


def build_model(spec: ModelFile, source: str, stature: float, body_mass: float) -> SkeletonModel:
    segs = [getattr(spec.segments, BODY_SEGMENT[b]) for b in BODY_NAMES]
    joints = [getattr(spec.joints, JOINT_KIND[j]) for j in JOINT_NAMES]
    # Torques scale with weight times lever arm, damping with inertia (m L^2).
    torque_scale = (body_mass / spec.reference.body_mass) * (stature / spec.reference.stature)
    damping_scale = torque_scale * (stature / spec.reference.stature)
    col = lambda items, attr: np.array([getattr(x, attr) for x in items],  # noqa: E731
                                       dtype=float)
    return SkeletonModel(
        source=source, stature=float(stature), body_mass=float(body_mass),
        mass=col(segs, "mass") * body_mass, length=col(segs, "length") * stature,
        com=col(segs, "com"), depth=col(segs, "depth") * stature,
        width=col(segs, "width") * stature,
        joint_lower=np.radians(col(joints, "lower")), joint_upper=np.radians(col(joints, "upper")),
        strength=col(joints, "strength") * torque_scale, kp=col(joints, "kp") * torque_scale,
        ki=col(joints, "ki") * torque_scale, kd=col(joints, "kd") * damping_scale,
        integral_limit=spec.integral_limit,
        standing_pose=np.radians([getattr(spec.standing_pose, JOINT_KIND[j])
                                  for j in JOINT_NAMES]),
        ankle_from_heel=spec.ankle_from_heel,
        arm_y=spec.layout.arm_y * stature, leg_y=spec.layout.leg_y * stature,
        hill=build_hill(spec.hill, torque_scale, joints, damping_scale))


def _servo_gain(spec: HillSpec, joints: list, name: str, scale: float) -> np.ndarray:
    """One servo gain per joint: the hill servo's override, else the joint's PID gain."""
    values = []
    for joint, spec_joint in zip(JOINT_NAMES, joints):
        override = getattr(getattr(spec.servo, JOINT_KIND[joint]), name)
        values.append(getattr(spec_joint, name) if override is None else override)
    return np.array(values, dtype=float) * scale


def build_hill(spec: HillSpec | None, torque_scale: float, pid_joints: list,
               damping_scale: float) -> HillModel | None:
    """Resolve the hill section for one body: torques scale like the strengths."""
    if spec is None:
        return None
    joints = [getattr(spec.joints, JOINT_KIND[j]) for j in JOINT_NAMES]

    def col(part: str, attr: str, scale: float = 1.0) -> np.ndarray:
        return np.array([getattr(getattr(j, part), attr) for j in joints], dtype=float) * scale

    return HillModel(
        flexion_peak=col("flexion", "peak", torque_scale),
        extension_peak=col("extension", "peak", torque_scale),
        flexion_speed=col("flexion", "max_speed"), extension_speed=col("extension", "max_speed"),
        flexion_half=col("flexion", "half_speed_torque"),
        extension_half=col("extension", "half_speed_torque"),
        passive_flexion_angle=np.radians(col("passive", "flexion_angle")),
        passive_extension_angle=np.radians(col("passive", "extension_angle")),
        passive_flexion_torque=col("passive", "flexion_torque", torque_scale),
        passive_flexion_stiffness=col("passive", "flexion_stiffness"),
        passive_extension_torque=col("passive", "extension_torque", torque_scale),
        passive_extension_stiffness=col("passive", "extension_stiffness"),
        activation_time=spec.activation_time, deactivation_time=spec.deactivation_time,
        eccentric_plateau=spec.eccentric_plateau,
        servo_kp=_servo_gain(spec, pid_joints, "kp", torque_scale),
        servo_ki=_servo_gain(spec, pid_joints, "ki", torque_scale),
        servo_kd=_servo_gain(spec, pid_joints, "kd", damping_scale))
