"""Joint power over an episode, and its high-frequency share: how much of it is chatter.

The validity report (``evolution_manager.validate``) fails a gait whose joint power has
more than a tenth of its variance above 30 Hz: muscles buzzing against the solver, not a
gait.  The skeleton logs every substep's joint powers here, so an episode's summary can
carry the same measure (``high_frequency_share``) and a fitness term can score it; both
use :func:`high_frequency_share`, the one rule.
"""

from __future__ import annotations

import numpy as np

CHATTER_CUTOFF_HZ = 30.0   # joint power above this is chatter, not gait (the report's line)


class JointPowerLog:
    """Every physics substep's joint powers tau * qd (W), one row per substep.

    ``add`` only extends two flat lists of floats; every ``BATCH`` substeps they
    become arrays (``fromiter`` on a flat list: nested lists convert 10 times slower)
    and one multiply writes their products into the rows: about 1.5 us a substep in
    all, in place of 3 us for a row write each.  The rows keep their size between
    episodes (``clear`` only rewinds) and double when full.
    """

    BATCH = 512

    def __init__(self, joints: int, capacity: int = 4096):
        self._rows = np.empty((capacity, joints))
        self._stored = 0
        self._torques: list = []
        self._velocities: list = []
        self._batch_values = self.BATCH * joints

    def clear(self) -> None:
        self._stored = 0
        self._torques.clear()
        self._velocities.clear()

    def add(self, torques, velocities) -> None:
        """Log one substep: each joint's torque (N m) and its velocity (rad/s) after it."""
        self._torques.extend(torques)
        self._velocities.extend(velocities)
        if len(self._torques) >= self._batch_values:
            self._flush()

    def _flush(self) -> None:
        count = len(self._torques) // self._rows.shape[1]
        if not count:
            return
        end = self._stored + count
        while end > len(self._rows):
            self._rows = np.concatenate([self._rows, np.empty_like(self._rows)])
        # Elementwise products: the same IEEE multiplications as tau * qd in Python.
        values = count * self._rows.shape[1]
        torques = np.fromiter(self._torques, float, values).reshape(count, -1)
        velocities = np.fromiter(self._velocities, float, values).reshape(count, -1)
        np.multiply(torques, velocities, out=self._rows[self._stored:end])
        self._stored = end
        self._torques.clear()
        self._velocities.clear()

    def powers(self) -> np.ndarray:
        """Return the logged rows, substeps x joints (a view: copy it to keep past a clear)."""
        self._flush()
        return self._rows[:self._stored]


def high_frequency_share(power: np.ndarray, dt: float,
                         cutoff_hz: float = CHATTER_CUTOFF_HZ) -> tuple[float, float]:
    """Share of the joint-power variance above ``cutoff_hz``, and its RMS (W).

    ``power`` is substeps x joints.  Each joint's power, its mean removed, goes through
    an FFT; the spectra of all joints are summed, so the joints doing the work weigh most.
    Squares are taken as re^2 + im^2 (exact elementwise operations, no ``hypot``), so
    the result does not depend on numpy's CPU dispatch.
    """
    if len(power) < 4:
        return 0.0, 0.0
    centred = power - power.mean(axis=0)
    transform = np.fft.rfft(centred, axis=0)
    spectrum = transform.real ** 2 + transform.imag ** 2
    freqs = np.fft.rfftfreq(len(power), dt)
    total = float(spectrum[1:].sum())
    high = float(spectrum[freqs > cutoff_hz].sum())
    if total <= 0.0:
        return 0.0, 0.0
    variance = float((centred ** 2).sum(axis=1).mean())
    return high / total, float(np.sqrt(variance * high / total))
