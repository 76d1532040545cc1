"""The muscle law: a vectorised, torque-limited PID toward each joint's target angle.

One call computes the 11 torques of one physics substep.  The derivative acts on
the measured velocity, not on the error, so a new target at a control step
gives no derivative kick.  The integral is bounded: its
torque contribution is clamped to ``integral_limit * strength`` (clamping
anti-windup), so the muscle can always overpower its own integral.
"""

from __future__ import annotations

import numpy as np

from msg_config.fixed_math import fixed_exp


class Muscles:
    """PID state and gains for all joints (arrays in JOINT_NAMES order)."""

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
        self.reset()

    def reset(self) -> None:
        self.integral_torque = np.zeros_like(self.kp)
        self.torque = np.zeros_like(self.kp)

    def compute(self, target: np.ndarray, angle, velocity) -> np.ndarray:
        """Torques for one substep; also kept in ``self.torque``.

        At 11 joints numpy's per-call overhead is the whole cost, so this uses few
        calls and np.minimum/np.maximum (0.5 us each) instead of np.clip (2.6 us).
        """
        error = target - angle
        self.integral_torque = np.minimum(
            np.maximum(self.integral_torque + self._ki_dt * error, self._low), self._high)
        raw = self.kp * error + self.integral_torque - self.kd * velocity
        self.torque = np.minimum(np.maximum(raw, self._weakest), self.strength)
        return self.torque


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


class HillMuscles(Muscles):
    """The PID as a servo, then per joint a flexor and an extensor between command and joint.

    Per substep (rows: 0 flexor, 1 extensor; all elementwise on (2, 11) arrays):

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
    * joint torque = ``a_f T_f f(s_f) - a_e T_e f(s_e) + passive``.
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
        self._excitation_gain = sign * np.where(self.peak > 0, 1.0 / safe, 0.0)
        self._speed_gain = sign / np.vstack([hill.flexion_speed, hill.extension_speed])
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
        self._passive_torque = np.vstack([hill.passive_flexion_torque,
                                          hill.passive_extension_torque])
        self._passive_rate = np.vstack([hill.passive_flexion_stiffness,
                                        hill.passive_extension_stiffness])
        self._passive_offset = np.vstack([hill.passive_flexion_angle,
                                          -hill.passive_extension_angle])
        self._passive_scaled_offset = self._passive_rate * self._passive_offset
        self._passive_scaled_sign = self._passive_rate * sign

    def reset(self) -> None:
        """Zero the PID integral, the activations and the torque."""
        super().reset()
        self.command = np.zeros_like(self.kp)
        self.activation = np.zeros((2, self.kp.size))
        self.active_torque = np.zeros((2, self.kp.size))
        self.passive_torque = np.zeros_like(self.kp)

    def compute(self, target: np.ndarray, angle, velocity) -> np.ndarray:
        """Return the joint torques of one substep; also kept in ``self.torque``.

        Written out in one function with few numpy calls: at this size each call's
        overhead (about 0.5 us) is the whole cost.
        """
        angle, velocity = np.array(angle, dtype=float), np.array(velocity, dtype=float)
        self.command = command = Muscles.compute(self, target, angle, velocity)
        excitation = np.minimum(np.maximum(command * self._excitation_gain, 0.0), 1.0)
        activation = self.activation
        rate = np.where(excitation > activation, self._rise, self._fall)
        self.activation = activation = activation + rate * (excitation - activation)
        self.active_torque = active = activation * self.peak * self._factor(velocity)
        self.passive_torque = passive = self.passive(angle)
        self.torque = active[0] - active[1] + passive
        return self.torque

    def _factor(self, velocity: np.ndarray) -> np.ndarray:
        speed = self._speed_gain * velocity      # + = shortening, 1 = the maximum speed
        shortening = np.minimum(np.maximum(speed, 0.0), 1.0)
        stretch = self._eccentric_slope * np.minimum(speed, 0.0)     # <= 0
        # Concentric branch (1 at zero speed, 0 from the maximum speed on) plus the
        # eccentric branch minus 1, (E - 1) x / (x - 1): one of the two terms is exact.
        return ((1.0 - shortening) / (1.0 + self.curvature * shortening)
                + self._plateau_gain * stretch / (stretch - 1.0))

    def torque_velocity(self, velocity) -> np.ndarray:
        """Return the (2, n) torque-velocity factors of flexors and extensors at ``velocity``."""
        return self._factor(np.asarray(velocity, dtype=float))

    def passive(self, angle) -> np.ndarray:
        """Return the passive joint torques at ``angle`` (ligaments near the limits).

        A side whose exponent is below PASSIVE_NEGLIGIBLE_EXPONENT (e^-12: under 7e-5
        N m) gives exactly 0; the others take :func:`fixed_exp` (the same bits on every
        CPU, unlike np.exp), one float at a time: most sides are far from their limits.
        """
        exponent = np.minimum(self._passive_scaled_sign * np.asarray(angle, dtype=float)
                              - self._passive_scaled_offset, PASSIVE_EXPONENT_CAP)
        factors = [fixed_exp(e) if e > PASSIVE_NEGLIGIBLE_EXPONENT else 0.0
                   for e in exponent.ravel().tolist()]
        rows = self._passive_torque * np.array(factors).reshape(exponent.shape)
        return rows[1] - rows[0]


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
