"""The muscle law: a vectorised, torque-limited PID toward each joint's target angle.

One call computes the 11 torques of one physics substep.  The derivative acts on
the measured velocity, not on the error, so a new target at a control step
gives no derivative kick.  The integral is bounded: its
torque contribution is clamped to ``integral_limit * strength`` (clamping
anti-windup), so the muscle can always overpower its own integral.
"""

from __future__ import annotations

import numpy as np


class Muscles:
    """PID state and gains for all joints (arrays in JOINT_NAMES order)."""

    def __init__(self, kp, ki, kd, strength, dt: float, integral_limit: float = 0.5):
        self.kp = np.asarray(kp, dtype=float).copy()
        self.ki = np.asarray(ki, dtype=float).copy()
        self.kd = np.asarray(kd, dtype=float).copy()
        self.strength = np.asarray(strength, dtype=float).copy()
        self.dt = float(dt)
        # Clamp of the integral state (rad s) so that ki * integral <= limit * strength.
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = np.where(self.ki > 0, integral_limit * self.strength / self.ki, 0.0)
        self._bound = bound
        self.integral = np.zeros_like(self.kp)
        self.torque = np.zeros_like(self.kp)

    def reset(self) -> None:
        self.integral[:] = 0.0
        self.torque[:] = 0.0

    def compute(self, target: np.ndarray, angle, velocity) -> np.ndarray:
        """Torques for one substep; also kept in ``self.torque``.

        Eight small numpy operations: at 11 joints numpy's per-call overhead
        dominates, so fewer calls is what makes it fast (about 7 us).
        """
        error = target - angle
        np.clip(self.integral + error * self.dt, -self._bound, self._bound, out=self.integral)
        self.torque = np.clip(self.kp * error + self.ki * self.integral - self.kd * velocity,
                              -self.strength, self.strength)
        return self.torque
