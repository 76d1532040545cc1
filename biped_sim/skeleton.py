"""The PyBullet world: a planar root chain carrying 12 boxes and 11 muscle joints.

Why it is built this way (measurements in shared/reference/physics-facts.md):

* Root = prismatic x -> prismatic z -> revolute pitch on massless dummy links
  from a fixed base: exactly 2 translations + 1 rotation, so nothing can leave
  the x-z plane (a constraint-based planar joint does not exist in PyBullet).
* Every joint axis is y; positive angles are anatomical flexion (see
  ``model.JOINT_AXIS_SIGN``).  Joint limits are the URDF's hard limits.
* Default motors are switched off on every movable joint (root chain too), and
  muscle torques are re-sent before every ``stepSimulation`` because a
  TORQUE_CONTROL command lasts for one step only.
* Collision layers as in a 2D game: each limb is its own layer, the torso and
  head a third; limbs collide within their layer only, everything with the
  ground.  PyBullet's filter rule is OR, so each side's mask excludes the other.
* ``deterministicOverlappingPairs`` right after connecting makes
  saveState/restoreState replays bit-identical.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from biped_sim.bullet import pybullet as p  # without the build banner
from biped_sim.config import SimConfig
from biped_sim.joint_power import JointPowerLog
from biped_sim.model import (JOINT_AXIS_SIGN, JOINT_BODIES, JOINT_KIND, SkeletonModel,
                             load_model)
from msg_config.interface import BODY_NAMES, JOINT_NAMES

ROOT_JOINTS = ("root_x", "root_z", "root_pitch")
# pybullet 3.2.7 crashes on a visual shape array of more than 16 shapes, or when
# any of its optional lists is left out.
TICKS = 15
TICK_SPACING = 0.5
GRAVITY = 9.81
# A contact deeper than this into the ground is a deep one.  The physical-validity
# report fails a gait whose 99th percentile is deeper (evolution_manager.validate:
# "ground penetration"), and ``fitness.penetration_weight`` scores the share of deep
# contacts, so both use this one limit.
DEEP_CONTACT_M = 0.005
# A physics substep is in flight when the ground carries at most this share of the body's
# weight.  The validity report's flight share is the share of such substeps, and
# ``fitness.flight_measure: load`` scores the same count, so both use this one limit.
FLIGHT_LOAD_SHARE = 0.05

# Collision filter bits.
GROUND_BIT = 1
LAYER_BITS = {"center": 2, "left_arm": 4, "right_arm": 8, "left_leg": 16, "right_leg": 32}
ALL_BODY_BITS = sum(LAYER_BITS.values())

COLORS = {"center": (0.85, 0.80, 0.72, 1), "left_arm": (0.25, 0.35, 0.60, 1),
          "left_leg": (0.25, 0.35, 0.60, 1), "right_arm": (0.95, 0.55, 0.25, 1),
          "right_leg": (0.95, 0.55, 0.25, 1)}


def body_layer(name: str) -> str:
    if name in ("torso", "head"):
        return "center"
    side, part = name.split("_", 1)
    return f"{side}_{'arm' if part in ('upper_arm', 'forearm') else 'leg'}"


# ------------------------------------------------------------------ URDF text

def _box_inertia(mass: float, dx: float, dy: float, dz: float) -> tuple[float, float, float]:
    return (mass * (dy * dy + dz * dz) / 12, mass * (dx * dx + dz * dz) / 12,
            mass * (dx * dx + dy * dy) / 12)


def _link_xml(name: str, mass: float, com, box_center, size, rgba, ixyz) -> str:
    xyz = lambda v: " ".join(repr(float(c)) for c in v)  # noqa: E731  (exact floats)
    box = (f'<origin xyz="{xyz(box_center)}"/><geometry><box size="{xyz(size)}"/></geometry>')
    return (f'<link name="{name}"><inertial><origin xyz="{xyz(com)}"/><mass value="{mass!r}"/>'
            f'<inertia ixx="{ixyz[0]!r}" iyy="{ixyz[1]!r}" izz="{ixyz[2]!r}" ixy="0" ixz="0" '
            f'iyz="0"/></inertial>'
            f'<visual>{box}<material name="{name}_m"><color rgba="{xyz(rgba)}"/></material>'
            f'</visual><collision>{box}</collision></link>')


def _dummy_link(name: str) -> str:
    return (f'<link name="{name}"><inertial><mass value="0"/>'
            f'<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>')


def _joint_xml(name, kind, parent, child, origin, axis, lower=None, upper=None, effort=0.0) -> str:
    xyz = lambda v: " ".join(repr(float(c)) for c in v)  # noqa: E731
    limit = ""
    if lower is not None:
        limit = f'<limit lower="{lower!r}" upper="{upper!r}" effort="{effort!r}" velocity="100"/>'
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz(origin)}"/><axis xyz="{xyz(axis)}"/>{limit}</joint>')


def _body_geometry(model: SkeletonModel, name: str):
    """(COM, box centre, box size) of one body in its link frame (at its proximal joint)."""
    b = model.body(name)
    length, com, depth, width = b["length"], b["com"], b["depth"], b["width"]
    if name == "torso":      # link frame at the torso COM (the root's pitch axis)
        return (0, 0, 0), (0, 0, (0.5 - com) * length), (depth, width, length)
    if name == "head":       # points up from the neck
        return (0, 0, com * length), (0, 0, 0.5 * length), (depth, width, length)
    if name.endswith("_foot"):  # the ankle sits on top of the foot
        heel = model.ankle_from_heel
        centre = (length * (0.5 - heel), 0, -0.5 * depth)
        return (length * (com - heel), 0, -0.5 * depth), centre, (length, width, depth)
    return (0, 0, -com * length), (0, 0, -0.5 * length), (depth, width, length)


def _joint_origin(model: SkeletonModel, joint: str):
    parent, child = JOINT_BODIES[joint]
    t = model.body("torso")
    side = 1.0 if joint.startswith("left_") else -1.0
    if joint == "neck":
        return (0, 0, (1 - t["com"]) * t["length"])
    if joint.endswith("_shoulder"):
        return (0, side * model.arm_y, (1 - t["com"]) * t["length"])
    if joint.endswith("_hip"):
        return (0, side * model.leg_y, -t["com"] * t["length"])
    return (0, 0, -model.body(parent)["length"])   # elbow, knee, ankle: end of the parent


def skeleton_urdf(model: SkeletonModel) -> str:
    """URDF text of the whole multibody: fixed base, planar root chain, 12 boxes."""
    parts = ['<?xml version="1.0"?><robot name="biped">', _dummy_link("world"),
             _dummy_link("root_x_link"), _dummy_link("root_z_link")]
    parts.append(_joint_xml("root_x", "prismatic", "world", "root_x_link", (0, 0, 0), (1, 0, 0),
                            -1e4, 1e4))
    parts.append(_joint_xml("root_z", "prismatic", "root_x_link", "root_z_link", (0, 0, 0),
                            (0, 0, 1), -1e4, 1e4))
    parts.append(_joint_xml("root_pitch", "continuous", "root_z_link", "torso", (0, 0, 0),
                            (0, 1, 0)))
    for name in BODY_NAMES:
        com, centre, size = _body_geometry(model, name)
        mass = float(model.mass[BODY_NAMES.index(name)])
        parts.append(_link_xml(name, mass, com, centre, size, COLORS[body_layer(name)],
                               _box_inertia(mass, *size)))
    for j, joint in enumerate(JOINT_NAMES):
        parent, child = JOINT_BODIES[joint]
        axis = (0, JOINT_AXIS_SIGN[JOINT_KIND[joint]], 0)
        parts.append(_joint_xml(joint, "revolute", parent, child, _joint_origin(model, joint),
                                axis, float(model.joint_lower[j]), float(model.joint_upper[j]),
                                float(model.strength[j])))
    parts.append("</robot>")
    return "\n".join(parts)


def positive_power(torques: list[float], velocities) -> float:
    """Sum of the joints' positive powers tau * qd (W), in joint order (plain floats).

    Negative work (a muscle braking) is not subtracted: muscles spend energy to
    brake too, so the positive part is the usual mechanical-cost measure.
    """
    total = 0.0
    for tau, qd in zip(torques, velocities):
        power = tau * qd
        if power > 0.0:
            total += power
    return total


def deepest_penetration(points) -> float | None:
    """How deep (m, >= 0) the deepest of ``points`` is in the ground; None if none touches.

    A point touches when its distance (PyBullet's field 8) is at most 0; the
    points within the contact margin above the ground do not.
    """
    nearest = min([pt[8] for pt in points], default=1.0)
    return -nearest if nearest <= 0.0 else None


def vertical_ground_force(points) -> float:
    """Return the vertical part (N) of the points' normal forces together (fields 9 and 7)."""
    total = 0.0
    for pt in points:
        total += pt[9] * abs(pt[7][2])
    return total


def _add_normal_forces(load: dict[int, float], points) -> None:
    """Add each contact point's normal force (PyBullet's field 9, N) to its link's total."""
    for pt in points:
        load[pt[3]] = load.get(pt[3], 0.0) + pt[9]


# ------------------------------------------------------------------ the world

class Skeleton:
    """One PyBullet DIRECT world with the ground and the skeleton; owns its client."""

    def __init__(self, sim: SimConfig | None = None, model: SkeletonModel | None = None):
        self.sim = sim or SimConfig()
        if model is None:
            model = load_model(self.sim.model_file, stature=self.sim.stature,
                               body_mass=self.sim.body_mass)
        self.model = model.with_strength_scale(self.sim.muscle_strength_scale)
        self.dt = 1.0 / self.sim.physics_hz
        self.substeps = self.sim.substeps
        self._touched_earlier: set[int] = set()   # contacts of the last step's earlier substeps
        self._load_earlier: dict[int, float] = {}  # their summed normal forces (foot_sensing load)
        self._points_now = None   # the last substep's ground contacts, read in step()
        self.power_log = JointPowerLog(len(JOINT_NAMES))   # every substep's tau * qd
        self.client = p.connect(p.DIRECT)
        cid = self.client
        # Must come first: bit-identical saveState/restoreState replays.
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=cid)
        p.setGravity(0, 0, -GRAVITY, physicsClientId=cid)
        self._set_engine_parameters()
        self.plane = self._make_ground()
        self.robot = self._load_robot()
        self._index_joints()
        self._disable_motors()
        self._set_collision_layers()
        self._set_dynamics()
        self.start_root = np.array([0.0, self.standing_root_height(), 0.0])
        self._put_in_standing_pose()
        self._state = p.saveState(physicsClientId=cid)
        self._clear_counters()
        self._read_all()

    # ---------------------------------------------------------------- building
    def _make_ground(self) -> int:
        cid = self.client
        shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        # Visual only (never touches physics): a grey slab.
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=[200, 1.0, 0.01],
                                     visualFramePosition=[150, 0, -0.01],
                                     rgbaColor=[0.55, 0.60, 0.55, 1], physicsClientId=cid)
        plane = p.createMultiBody(0, shape, visual, physicsClientId=cid)
        # Ground ticks for the renderer, moved along with the camera.  A body without
        # a collision shape never touches the physics; it exists in every world so
        # saveState/restoreState (which needs the same bodies) works after rendering.
        n = TICKS
        ticks = p.createVisualShapeArray(
            shapeTypes=[p.GEOM_BOX] * n, halfExtents=[[0.012, 1.0, 0.0105]] * n,
            visualFramePositions=[[i * TICK_SPACING, 0, -0.01] for i in range(n)],
            rgbaColors=[[0.2, 0.22, 0.2, 1]] * n, fileNames=[""] * n,  # all lists: see TICKS
            meshScales=[[1, 1, 1]] * n, radii=[0.1] * n, lengths=[0.1] * n,
            visualFrameOrientations=[[0, 0, 0, 1]] * n, physicsClientId=cid)
        self.ticks = p.createMultiBody(0, -1, ticks, physicsClientId=cid)
        return plane

    def _load_robot(self) -> int:
        flags = p.URDF_USE_INERTIA_FROM_FILE
        if self.sim.self_collision:
            flags |= p.URDF_USE_SELF_COLLISION | p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="biped_")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(skeleton_urdf(self.model))
            return p.loadURDF(path, useFixedBase=True, flags=flags, physicsClientId=self.client)
        finally:
            os.unlink(path)

    def _index_joints(self) -> None:
        by_joint, by_link = {}, {}
        for i in range(p.getNumJoints(self.robot, physicsClientId=self.client)):
            info = p.getJointInfo(self.robot, i, physicsClientId=self.client)
            by_joint[info[1].decode()] = i
            by_link[info[12].decode()] = i
        self.root_ids = [by_joint[n] for n in ROOT_JOINTS]
        self.joint_ids = [by_joint[n] for n in JOINT_NAMES]
        self.all_ids = self.root_ids + self.joint_ids
        self.body_links = [by_link[n] for n in BODY_NAMES]
        self.link_of = dict(zip(BODY_NAMES, self.body_links))
        self.masses = self.model.mass.copy()
        self.total_mass = float(self.masses.sum())
        self._flight_floor = FLIGHT_LOAD_SHARE * self.total_mass * GRAVITY   # N

    def _disable_motors(self) -> None:
        # Default velocity motors would otherwise hold every joint, root included.
        p.setJointMotorControlArray(self.robot, self.all_ids, p.VELOCITY_CONTROL,
                                    forces=[0.0] * len(self.all_ids), physicsClientId=self.client)

    def _set_collision_layers(self) -> None:
        cid = self.client
        p.setCollisionFilterGroupMask(self.plane, -1, GROUND_BIT, ALL_BODY_BITS,
                                      physicsClientId=cid)
        for name, link in self.link_of.items():
            layer = body_layer(name)
            bit = LAYER_BITS[layer]
            own = bit if (self.sim.self_collision and layer != "center") else 0
            p.setCollisionFilterGroupMask(self.robot, link, bit, GROUND_BIT | own,
                                          physicsClientId=cid)

    def _set_engine_parameters(self) -> None:
        """Set the step and every solver parameter explicitly (SimConfig.engine)."""
        e = self.sim.engine
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.dt, numSubSteps=0, numSolverIterations=self.sim.solver_iterations,
            erp=e.joint_erp, contactERP=e.contact_erp, frictionERP=e.friction_erp,
            globalCFM=e.global_cfm, useSplitImpulse=int(e.split_impulse),
            splitImpulsePenetrationThreshold=e.split_impulse_penetration_threshold,
            contactBreakingThreshold=e.contact_breaking_threshold, contactSlop=e.contact_slop,
            restitutionVelocityThreshold=e.restitution_velocity_threshold,
            warmStartingFactor=e.warm_starting_factor,
            solverResidualThreshold=e.solver_residual_threshold,
            enableConeFriction=int(e.cone_friction),
            numNonContactInnerIterations=e.non_contact_inner_iterations,
            physicsClientId=self.client)

    def _set_dynamics(self) -> None:
        """Friction, bounce, contact model, damping and velocity clamp of every body."""
        # PyBullet multiplies the two friction coefficients: ground x link.
        e, cid = self.sim.engine, self.client
        surface = dict(rollingFriction=e.rolling_friction, spinningFriction=e.spinning_friction,
                       restitution=e.restitution)
        if e.contact_stiffness is not None:
            surface.update(contactStiffness=e.contact_stiffness, contactDamping=e.contact_damping)
        p.changeDynamics(self.plane, -1, lateralFriction=self.sim.ground_friction, **surface,
                         physicsClientId=cid)
        for link in self.body_links:
            p.changeDynamics(self.robot, link, lateralFriction=e.link_friction, **surface,
                             linearDamping=e.linear_damping, angularDamping=e.angular_damping,
                             physicsClientId=cid)
            # A call of its own: pybullet 3.2.7 ignores lateralFriction given together
            # with maxJointVelocity (the link kept the URDF default 0.5; measured).
            p.changeDynamics(self.robot, link, maxJointVelocity=e.max_joint_velocity,
                             physicsClientId=cid)
        for jid in self.joint_ids:
            p.changeDynamics(self.robot, jid, jointDamping=e.joint_damping, physicsClientId=cid)

    def standing_root_height(self) -> float:
        """Torso COM height with straight legs and the soles on the ground."""
        t = self.model.body("torso")
        return self.model.hip_height + t["com"] * t["length"]

    def _put_in_standing_pose(self) -> None:
        cid = self.client
        for jid, value in zip(self.root_ids, self.start_root):
            p.resetJointState(self.robot, jid, float(value), 0.0, physicsClientId=cid)
        for jid, value in zip(self.joint_ids, self.model.standing_pose):
            p.resetJointState(self.robot, jid, float(value), 0.0, physicsClientId=cid)

    # ---------------------------------------------------------------- running
    def restore(self) -> None:
        """Back to the saved standing state (cheap: no rebuild)."""
        cid = self.client
        # restoreState keeps Bullet's persistent contact manifolds (and their
        # warm-start impulses) from the previous episode's last step, which made
        # an episode depend on the one before it.  Moving the skeleton far away
        # for one collision pass empties them; then the saved state comes back.
        p.restoreState(self._state, physicsClientId=cid)
        p.resetBasePositionAndOrientation(self.robot, [0.0, 0.0, 1000.0], [0, 0, 0, 1],
                                          physicsClientId=cid)
        p.performCollisionDetection(physicsClientId=cid)
        p.restoreState(self._state, physicsClientId=cid)
        p.performCollisionDetection(physicsClientId=cid)
        self._touched_earlier, self._load_earlier, self._points_now = set(), {}, None
        self._clear_counters()
        self._read_all()

    def _clear_counters(self) -> None:
        self.positive_work = 0.0      # J: the muscles' positive work since the last restore
        self.touching_substeps = 0    # substeps with a body in the ground since then
        self.deep_substeps = 0        # ... whose deepest contact was deeper than DEEP_CONTACT_M
        self.unloaded_substeps = 0    # substeps with <= FLIGHT_LOAD_SHARE of the weight carried
        self.power_log.clear()        # the joint powers of every substep since then

    def push(self, joint_velocities) -> None:
        """Give the 11 muscle joints these velocities (rad/s), keeping every angle."""
        for jid, angle, velocity in zip(self.joint_ids, self.q.tolist(), joint_velocities):
            p.resetJointState(self.robot, jid, angle, float(velocity),
                              physicsClientId=self.client)
        self.refresh()

    def refresh(self) -> None:
        """Re-read the joint states after changing them from outside (resetJointState)."""
        p.performCollisionDetection(physicsClientId=self.client)
        self._touched_earlier, self._load_earlier, self._points_now = set(), {}, None
        self._read_all()

    def _read_all(self) -> None:
        columns = tuple(zip(*p.getJointStates(self.robot, self.all_ids,
                                              physicsClientId=self.client)))
        q, qd = np.array(columns[0]), np.array(columns[1])
        self.root_q, self.root_qd = q[:3], qd[:3]
        self.q, self.qd = q[3:], qd[3:]

    def step(self, muscles, targets: np.ndarray, observer=None) -> None:
        """One control step: ``substeps`` physics steps, the muscle PID run before each.

        ``observer(skeleton, torque)``, if given, is called after every physics
        substep with the torques (N m, JOINT_NAMES order) that substep applied.
        """
        cid, robot, ids = self.client, self.robot, self.joint_ids
        q, qd = self.q, self.qd
        every_substep = self.sim.contact_sensing == "control_step"
        sense_load = every_substep and self.sim.foot_sensing == "load"
        touched: set[int] = set()
        load: dict[int, float] = {}
        work, forces = 0.0, None
        log = self.power_log
        goal = targets.tolist()   # once per control step, not per substep
        for k in range(self.substeps):
            if k:
                # Tuples go straight into the muscle law (no array building here).
                q, qd, _, _ = zip(*p.getJointStates(robot, ids, physicsClientId=cid))
                work += positive_power(forces, qd)   # the last substep's torque at its outcome
                log.add(forces, qd)
            # A list parses faster than an ndarray in pybullet (1.5 vs 2.3 us).
            forces = muscles.compute_list(goal, q, qd)
            p.setJointMotorControlArray(robot, ids, p.TORQUE_CONTROL, forces=forces,
                                        physicsClientId=cid)
            p.stepSimulation(physicsClientId=cid)
            if observer is not None:
                observer(self, forces)
            points = self.ground_contact_points()
            self._count_substep(points)
            if every_substep and k + 1 < self.substeps:
                touched |= {pt[3] for pt in points}
                if sense_load:
                    _add_normal_forces(load, points)
        self._touched_earlier, self._load_earlier = touched, load
        self._points_now = points
        self._read_all()
        velocities = self.qd.tolist()
        self.positive_work += (work + positive_power(forces, velocities)) * self.dt
        log.add(forces, velocities)

    def ground_contact_points(self) -> list[tuple]:
        """Return the skeleton's contact points with the ground now (PyBullet's tuples)."""
        return p.getContactPoints(self.robot, self.plane, physicsClientId=self.client)

    def _count_substep(self, points) -> None:
        self.unloaded_substeps += vertical_ground_force(points) <= self._flight_floor
        deepest = deepest_penetration(points)
        if deepest is not None:
            self.touching_substeps += 1
            self.deep_substeps += deepest > DEEP_CONTACT_M

    def joint_states_now(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions, velocities) of the 3 root and 11 muscle joints, read now."""
        columns = tuple(zip(*p.getJointStates(self.robot, self.all_ids,
                                              physicsClientId=self.client)))
        return np.array(columns[0]), np.array(columns[1])

    def ground_contact_links(self) -> set[int]:
        """Links touching the ground now, or during the last control step (contact_sensing)."""
        return self.ground_contacts()[0]

    def ground_contacts(self, with_loads: bool = False) -> tuple[set[int], dict | None]:
        """Touching links and, ``with_loads``, their normal ground forces (N): one contact read.

        Touching: now, or during the last control step (``contact_sensing: control_step``).
        Forces: now, or with ``control_step`` the mean over all the last control step's
        substeps, a force sensor that integrates over the control period (a rigid
        contact's force comes in impulses that one substep can miss).
        """
        points = self._points_now if self._points_now is not None else self.ground_contact_points()
        touching = {pt[3] for pt in points} | self._touched_earlier
        if not with_loads:
            return touching, None
        load = dict(self._load_earlier)
        _add_normal_forces(load, points)
        if self.sim.contact_sensing == "control_step":
            load = {link: force / self.substeps for link, force in load.items()}
        return touching, load

    def link_states(self, velocity: bool = False):
        """(positions 12x3, linear velocities 12x3 or None) of the body COMs."""
        states = p.getLinkStates(self.robot, self.body_links, computeLinkVelocity=int(velocity),
                                 physicsClientId=self.client)
        columns = tuple(zip(*states))
        return np.array(columns[0]), (np.array(columns[6]) if velocity else None)

    def out_of_plane_tilt(self) -> np.ndarray:
        """Per body, how far its y axis has turned away from world y (rad, ~0 = in plane).

        Roll and yaw from Euler angles jump by pi when the pitch passes 90 degrees,
        so the planarity check measures the body's y axis directly.
        """
        states = p.getLinkStates(self.robot, self.body_links, physicsClientId=self.client)
        tilt = []
        for s in states:
            y_axis = np.array(p.getMatrixFromQuaternion(s[1])).reshape(3, 3)[:, 1]
            tilt.append(np.linalg.norm(y_axis - (0.0, 1.0, 0.0)))
        return np.array(tilt)

    def self_contacts(self) -> list[tuple[str, str]]:
        """Pairs of bodies of the skeleton touching each other."""
        names = {link: name for name, link in self.link_of.items()}
        points = p.getContactPoints(self.robot, self.robot, physicsClientId=self.client)
        return sorted({tuple(sorted((names[pt[3]], names[pt[4]]))) for pt in points})

    def close(self) -> None:
        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may already be gone
            pass
