"""The muscle law: a vectorised, torque-limited PID toward each joint's target angle.

One call computes the 11 torques of one physics substep.  The derivative acts on
the measured velocity, not on the error, so a new target at a control step
gives no derivative kick.  The integral is bounded: its
torque contribution is clamped to ``integral_limit * strength`` (clamping
anti-windup), so the muscle can always overpower its own integral.
"""

from __future__ import annotations

import ast

import numpy as np

from msg_config.fixed_math import exp_lines, fixed_exp, generated_namespace


def _floats(values):
    """Return an array's values as a list of floats; a list or tuple (PyBullet's) as it is."""
    return values.tolist() if isinstance(values, np.ndarray) else values


class Muscles:
    """PID state and gains for all joints (arrays in JOINT_NAMES order).

    Computed joint by joint in Python floats: at 11 joints a numpy call's overhead
    (about 0.5 us) was the whole cost.  Each operation is the one numpy's elementwise
    version did, in the same order (``np.maximum(x, lo)`` is ``lo if x < lo else x``:
    the same result for every float, NaN and signed zeros included), so the bits
    are those of the vectorised law (the v1 replays in test_results pin them).
    """

    def __init__(self, kp, ki, kd, strength, dt: float, integral_limit: float = 0.5):
        self.kp = np.asarray(kp, dtype=float).copy()
        self.ki = np.asarray(ki, dtype=float).copy()
        self.kd = np.asarray(kd, dtype=float).copy()
        self.strength = np.asarray(strength, dtype=float).copy()
        self.dt = float(dt)
        # The integral is kept in torque units (ki * sum(e dt)): one multiply less
        # per substep, and the anti-windup clamp is simply a fraction of strength.
        self._ki_dt = self.ki * self.dt
        self._high = integral_limit * self.strength
        self._low = -self._high
        self._weakest = -self.strength
        self._gains = tuple(zip(*(a.tolist() for a in (
            self.kp, self._ki_dt, self.kd, self._low, self._high, self._weakest,
            self.strength))))
        self._law = unrolled_law(_pid_joint_lines(),
                                 [dict(zip(SERVO_GAINS, g)) for g in self._gains],
                                 "integral, target, angle, velocity", "pid_law")
        self.reset()

    def reset(self) -> None:
        self._integral = [0.0] * len(self._gains)
        self._torque = [0.0] * len(self._gains)

    @property
    def integral_torque(self) -> np.ndarray:
        """Return the PID integrals in torque units (N m), a copy."""
        return np.array(self._integral)

    @integral_torque.setter
    def integral_torque(self, values) -> None:
        self._integral = _floats(values)

    @property
    def torque(self) -> np.ndarray:
        """Return the torques of the last substep (N m), a copy."""
        return np.array(self._torque)

    def compute(self, target, angle, velocity) -> np.ndarray:
        """Return the torques for one substep as an array (also kept in ``torque``)."""
        return np.array(self.compute_list(target, angle, velocity))

    def compute_list(self, target, angle, velocity) -> list[float]:
        """Return the torques for one substep as a list of floats (the skeleton's path)."""
        self._torque = self._law(self._integral, _floats(target), _floats(angle),
                                 _floats(velocity))
        return self._torque


# Muscle models a SimConfig can name; "pid_v1" is the paper's PID torque, unchanged.
MUSCLE_MODELS = ("pid_v1", "hill")
# The passive torque's exponent is capped at this many e-folds past a limit (only
# a guard against overflow: the joint limit stops the joint long before).
PASSIVE_EXPONENT_CAP = 5.0
# Below this exponent a passive torque is exactly 0 (e^-12 = 6e-6 of k_e or k_f, whose
# largest is 11 N m: under 7e-5 N m, against muscle torques of tens to hundreds).
PASSIVE_NEGLIGIBLE_EXPONENT = -12.0
# Geyer & Herr's eccentric branch: slope at zero speed (N - 1)(1 + 7.56 K).
ECCENTRIC_SLOPE_FACTOR = 7.56


# ------------------------------------------------- the laws, each formula written once
#
# Each formula is a list of source lines (floats only), compiled into the per-value
# helpers below, into the reference loops over the joints (_pid_law, _hill_law) and,
# once per muscle set, into the same lines unrolled over its 11 joints with their
# constants written in (unrolled_law), which is what runs every substep: one
# definition, and no function call inside the law (the exponential is fixed_exp's
# own lines).

def _servo_lines(out: str) -> list[str]:
    """Source lines: ``out`` = the torque-limited PID of joint ``j``, its integral clamped."""
    return ["error = target[j] - q",
            "held = integral[j] + ki_dt * error",
            "held = low if held < low else held",
            "held = high if held > high else held",
            "integral[j] = held",
            "raw = kp * error + held - kd * qd",
            "raw = weakest if raw < weakest else raw",
            f"{out} = strongest if raw > strongest else raw"]


def _torque_velocity_lines(speed: str, slope: str, curvature: str, out: str) -> list[str]:
    """Source lines: ``out`` = the torque-velocity factor (``gain`` = plateau - 1).

    Concentric branch (1 at zero speed, 0 from the maximum speed on) plus the
    eccentric branch minus 1, (E - 1) x / (x - 1) with x = slope * min(speed, 0):
    one of the two terms is exact.
    """
    return [f"sh = 0.0 if {speed} < 0.0 else {speed}",
            "sh = 1.0 if sh > 1.0 else sh",
            f"st = {slope} * (0.0 if {speed} > 0.0 else {speed})",
            f"{out} = (1.0 - sh) / (1.0 + {curvature} * sh) + gain * st / (st - 1.0)"]


def _passive_lines(rate_sign: str, rate_offset: str, torque: str, angle: str,
                   out: str) -> list[str]:
    """Source lines: ``out`` = k exp(min(c (s q - q0), cap)), 0 below the negligible exponent.

    The exponential is fixed_exp's (its clip to +-700 cannot act: the exponent is
    capped at 5 and only taken above -12).
    """
    cap, floor = repr(PASSIVE_EXPONENT_CAP), repr(PASSIVE_NEGLIGIBLE_EXPONENT)
    return [f"z = {rate_sign} * {angle} - {rate_offset}",
            f"z = {cap} if z > {cap} else z",
            f"if z > {floor}:",
            *("    " + line for line in exp_lines("z", "x")),
            f"    {out} = {torque} * x",
            "else:",
            f"    {out} = {torque} * 0.0"]


def _muscle_lines(row: int) -> list[str]:
    """Source lines of one muscle (row 0 flexor, 1 extensor) of joint ``j`` in the loop."""
    a = f"act{row}"
    return [f"e = u * x{row}", "e = 0.0 if e < 0.0 else e", "e = 1.0 if e > 1.0 else e",
            f"a = {a}[j]", "a = a + (rise if e > a else fall) * (e - a)", f"{a}[j] = a",
            f"sp = s{row} * qd",
            *_torque_velocity_lines("sp", f"sl{row}", f"c{row}", "f"),
            f"side{row} = on{row}[j] = a * pk{row} * f"]


SERVO_GAINS = ("kp", "ki_dt", "kd", "low", "high", "weakest", "strongest")
MUSCLE_CONSTANTS = ("x", "s", "sl", "c", "pk", "rs", "ro", "pt")   # + row: x0 ... pt1


def _pid_joint_lines() -> list[str]:
    """Source lines of one joint ``j`` of the PID law; its torque goes to ``tau``."""
    return ["q = angle[j]", "qd = velocity[j]", *_servo_lines("tau")]


def _hill_joint_lines() -> list[str]:
    """Source lines of one joint ``j`` of the hill law; its torque goes to ``tau``."""
    return ["q = angle[j]", "qd = velocity[j]", *_servo_lines("u"), "command[j] = u",
            *_muscle_lines(0), *_muscle_lines(1),
            *_passive_lines("rs1", "ro1", "pt1", "q", "p1"),
            *_passive_lines("rs0", "ro0", "pt0", "q", "p0"),
            "passive[j] = p = p1 - p0", "tau = side0 - side1 + p"]


HILL_STATE = "integral, target, angle, velocity, act0, act1, on0, on1, passive, command"


def _law_source() -> str:
    """Source of the two helpers and of the reference loops over the joints.

    The loops take each joint's constants as arguments; the muscles run the
    same lines unrolled, with the constants written in (:func:`unrolled_law`).
    """
    rows = ", ".join(f"({', '.join(c + str(r) for c in MUSCLE_CONSTANTS)})" for r in (0, 1))
    gains = f"({', '.join(SERVO_GAINS)})"

    def loop(head, lines):
        return [f"for j, {head} in enumerate(joints):", *("    " + line for line in lines),
                "    out.append(tau)"]
    blocks = {
        "torque_velocity_factor(speed, slope, curvature, gain)":
            _torque_velocity_lines("speed", "slope", "curvature", "f") + ["return f"],
        "passive_side(rate_sign, rate_offset, torque, angle)":
            _passive_lines("rate_sign", "rate_offset", "torque", "angle", "p") + ["return p"],
        "pid_law(joints, integral, target, angle, velocity)":
            ["out = []", *loop(gains, _pid_joint_lines()), "return out"],
        f"hill_law(joints, rise, fall, gain, {HILL_STATE})":
            ["out = []", *loop(f"({gains}, {rows})", _hill_joint_lines()), "return out"],
    }
    return "".join(f"def {head}:\n" + "".join(f"    {line}\n" for line in body)
                   for head, body in blocks.items())


_LAW = generated_namespace()
exec(compile(_law_source(), "<biped_sim.muscles:laws>", "exec"), _LAW)  # noqa: S102
torque_velocity_factor = _LAW["torque_velocity_factor"]
torque_velocity_factor.__doc__ = ("Return one muscle's torque-velocity factor at ``speed`` "
                                  "(+ = shortening, 1 = the maximum speed).")
passive_side = _LAW["passive_side"]
passive_side.__doc__ = "Return one side's passive torque magnitude (N m) at ``angle``."
_pid_law = _LAW["pid_law"]
_hill_law = _LAW["hill_law"]


class _WriteIn(ast.NodeTransformer):
    """Replace the names of one joint's constants (and ``j``) by their values; rename some."""

    def __init__(self, values: dict, renames: dict):
        self.values, self.renames = values, renames

    def visit_Name(self, node):
        if isinstance(node.ctx, ast.Load) and node.id in self.values:
            return ast.copy_location(ast.Constant(self.values[node.id]), node)
        if node.id in self.renames:
            return ast.copy_location(ast.Name(self.renames[node.id], node.ctx), node)
        return node


def unrolled_law(joint_lines: list[str], joints: list[dict], state: str, name: str):
    """Compile ``joint_lines`` once per joint, each joint's constants written in.

    ``joints[j]`` maps constant names to floats.  The same operations on the same
    floats in the same order as the reference loop (a float's repr reads back as
    the same float, and CPython folds only constant-with-constant operations,
    with the same IEEE arithmetic), so the same bits; but no loop, no tuple
    unpacking and no list building per substep: about a third of the law's time.
    The function takes ``state`` and returns the torques as a list.
    """
    body = []
    for j, values in enumerate(joints):
        tree = ast.parse("\n".join(joint_lines))
        tree = _WriteIn({**values, "j": j}, {"tau": f"tau{j}"}).visit(tree)
        body += [f"# joint {j}", *ast.unparse(ast.fix_missing_locations(tree)).splitlines()]
    torques = ", ".join(f"tau{j}" for j in range(len(joints)))
    source = "\n".join([f"def {name}({state}):", *("    " + line for line in body),
                        f"    return [{torques}]"]) + "\n"
    namespace = generated_namespace()
    exec(compile(source, f"<biped_sim.muscles:{name}>", "exec"), namespace)  # noqa: S102
    return namespace[name]


class HillMuscles(Muscles):
    """The PID as a servo, then per joint a flexor and an extensor between command and joint.

    Per substep (rows: 0 flexor, 1 extensor; per joint):

    * command ``u`` = the PID torque (the paper's law and gains, clamped to the larger
      of ``strength`` and the stronger direction's peak);
    * excitation ``e = clip(+u / T_flex, 0, 1)``, ``clip(-u / T_ext, 0, 1)``;
    * activation, first order, exact for ``e`` held over the substep:
      ``a += (e - a) (1 - exp(-dt / tau))``, tau = activation or deactivation time;
    * torque-velocity, with ``s`` the shortening speed over the maximum speed:
      ``(1 - s) / (1 + K s)`` shortening (0 beyond ``s = 1``),
      ``E - (E - 1) / (1 + (1 + 7.56 K) |s|)`` lengthening (plateau ``E``);
    * passive: ``k_e exp(c_e (q_e - q)) - k_f exp(c_f (q - q_f))``, q_e and q_f near
      the extension and flexion limits (ligaments and tissue, Riener & Edrich 1999);
      a side below ``PASSIVE_NEGLIGIBLE_EXPONENT`` is 0;
    * joint torque = ``a_f T_f f(s_f) - a_e T_e f(s_e) + passive``.

    The exponentials are :func:`msg_config.fixed_math.fixed_exp` (numpy's ``exp``
    picks its kernel, and its last bits, by CPU feature).
    """

    def __init__(self, kp, ki, kd, strength, dt: float, integral_limit: float, hill):
        peak = np.vstack([hill.flexion_peak, hill.extension_peak])
        # The servo's command may reach the strongest direction's peak (the PID's own
        # strength clamp would otherwise cap a muscle that is stronger than it).
        command_limit = np.maximum(np.asarray(strength, dtype=float), peak.max(axis=0))
        super().__init__(kp, ki, kd, command_limit, dt, integral_limit)
        sign = np.array([[1.0], [-1.0]])
        self.peak = peak
        safe = np.where(self.peak > 0, self.peak, 1.0)
        # Signed so that one multiply gives both rows' excitations from the command.
        excitation_gain = sign * np.where(self.peak > 0, 1.0 / safe, 0.0)
        speed_gain = sign / np.vstack([hill.flexion_speed, hill.extension_speed])
        half = np.vstack([hill.flexion_half, hill.extension_half])
        self.curvature = 1.0 / half - 2.0      # (1 - 1/2) / (1 + K/2) = half
        self.plateau = float(hill.eccentric_plateau)
        self._plateau_gain = self.plateau - 1.0
        self._eccentric_slope = 1.0 + ECCENTRIC_SLOPE_FACTOR * self.curvature
        self.activation_time = float(hill.activation_time)
        self.deactivation_time = float(hill.deactivation_time)
        # fixed_exp, not np.exp: numpy's exp kernels (AVX-512, AVX2, plain) differ in
        # their last bits, and so would every episode on another CPU (test_muscles).
        self._rise = 1.0 - fixed_exp(-self.dt / self.activation_time)
        self._fall = 1.0 - fixed_exp(-self.dt / self.deactivation_time)
        # Passive rows: 0 the flexion (upper) limit, pushing back (-); 1 the lower limit (+).
        passive_torque = np.vstack([hill.passive_flexion_torque, hill.passive_extension_torque])
        rate = np.vstack([hill.passive_flexion_stiffness, hill.passive_extension_stiffness])
        offset = np.vstack([hill.passive_flexion_angle, -hill.passive_extension_angle])
        # Per joint, per row (flexor, extensor): the constants of one muscle.
        columns = [np.asarray(a).T.tolist() for a in (
            excitation_gain, speed_gain, self._eccentric_slope, self.curvature, self.peak,
            rate * sign, rate * offset, passive_torque)]
        self._muscles = tuple(tuple(tuple(c[j][row] for c in columns) for row in (0, 1))
                              for j in range(self.kp.size))
        self._joints = tuple((gains, *rows) for gains, rows in zip(self._gains, self._muscles))
        law_constants = {"rise": self._rise, "fall": self._fall, "gain": self._plateau_gain}
        self._law = unrolled_law(_hill_joint_lines(), [
            {**dict(zip(SERVO_GAINS, gains)), **law_constants,
             **{f"{c}{row}": v for row in (0, 1) for c, v in zip(MUSCLE_CONSTANTS, rows[row])}}
            for gains, *rows in self._joints], HILL_STATE, "hill_law")

    def reset(self) -> None:
        """Zero the PID integral, the activations and the torque."""
        super().reset()
        n = len(self._gains)
        self._command = [0.0] * n
        self._activation = [[0.0] * n, [0.0] * n]
        self._active = [[0.0] * n, [0.0] * n]
        self._passive = [0.0] * n

    command = property(lambda self: np.array(self._command),
                       doc="the servo's command of the last substep (N m), a copy")
    activation = property(lambda self: np.array(self._activation),
                          doc="(2, n) activations of flexors and extensors, a copy")
    active_torque = property(lambda self: np.array(self._active),
                             doc="(2, n) active torque magnitudes of the last substep, a copy")
    passive_torque = property(lambda self: np.array(self._passive),
                              doc="passive joint torques of the last substep (N m), a copy")

    def compute_list(self, target, angle, velocity) -> list[float]:
        """Return the joint torques of one substep as floats; also kept in ``torque``."""
        self._torque = self._law(self._integral, _floats(target), _floats(angle),
                                 _floats(velocity), *self._activation, *self._active,
                                 self._passive, self._command)
        return self._torque

    def torque_velocity(self, velocity) -> np.ndarray:
        """Return the (2, n) torque-velocity factors of flexors and extensors at ``velocity``."""
        qd = _floats(np.asarray(velocity, dtype=float).reshape(-1))
        return np.array([[torque_velocity_factor(m[row][1] * v, m[row][2], m[row][3],
                                                 self._plateau_gain)
                          for m, v in zip(self._muscles, qd)] for row in (0, 1)])

    def passive(self, angle) -> np.ndarray:
        """Return the passive joint torques at ``angle`` (ligaments near the limits)."""
        q = _floats(np.asarray(angle, dtype=float).reshape(-1))
        return np.array([passive_side(*m[1][5:], a) - passive_side(*m[0][5:], a)
                         for m, a in zip(self._muscles, q)])


def make_muscles(kind: str, model, dt: float) -> Muscles:
    """Build the muscles of ``model`` for SimConfig.muscle_model ``kind``."""
    from msg_config.config import ConfigError
    if kind == "pid_v1":
        return Muscles(model.kp, model.ki, model.kd, model.strength, dt, model.integral_limit)
    if kind == "hill":
        if model.hill is None:
            raise ConfigError(model.source, "hill", "a hill section (muscle_model 'hill')",
                              "nothing (the key is missing)")
        hill = model.hill
        return HillMuscles(hill.servo_kp, hill.servo_ki, hill.servo_kd, model.strength, dt,
                           model.integral_limit, hill)
    raise ConfigError("<arguments>", "muscle_model", f"one of {list(MUSCLE_MODELS)}", kind)
