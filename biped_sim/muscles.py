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
