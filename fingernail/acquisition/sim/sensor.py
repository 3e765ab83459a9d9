"""Simulated ATI Nano17 force/torque sensor (§2.3.1, §A.1.2).

The true wrench (force of the finger on the plate, sensor frame; torques about the sensor
origin) is turned into six gauge voltages with the inverse of the manufacturer's
calibration matrix (eq. A.1), low-pass filtered (the custom 40 Hz filter, taken as a
first-order RC stage: a second-order Butterworth at 40 Hz adds enough phase lag to make
Table 2.2's F_z loop limit-cycle on a stiffening pad), disturbed by gauge noise sized so that the force resolution is ≈ 0.78 mN,
quantised by the 16-bit ±10 V S626 input, and mapped back through eq. A.1. Forces come
out in N, torques in N·mm (the units of A.1's matrix). Beyond 17 N normal or 12 N shear the
sensor saturates (a fault).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter

CALIBRATION_A1 = np.array([
    [-0.0001, 0.0638, -0.1052, 1.7541, 0.0284, -1.6721],
    [-0.0476, -1.9468, -0.0302, 1.0996, -0.0567, 0.8878],
    [1.8590, 0.0072, 1.9666, -0.0315, 1.7720, -0.0150],
    [0.3781, 0.2180, 10.6226, -0.2446, -10.3128, -0.0379],
    [-11.8349, -0.0240, 6.8510, 0.0358, 5.4326, -0.1363],
    [-0.0965, -7.0361, 0.4954, -7.1050, -0.0145, -6.5864],
])
"""Eq. A.1: ``[Fx Fy Fz τx τy τz] = C @ [s1 … s6]`` (N, N·mm per volt)."""


@dataclass(frozen=True)
class SensorParams:
    cutoff_hz: float = 40.0
    filter_order: int = 1   # "custom-built low-pass filter" (§A.1.2): a first-order RC stage
    noise_v: float = 0.3e-3        # gauge-voltage noise σ [V] → ≈ 0.8 mN force noise
    adc_range_v: float = 10.0
    adc_bits: int = 16
    max_normal_N: float = 17.0
    max_shear_N: float = 12.0


def gauge_filter(params: SensorParams, dt_s: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """The gauge low-pass ``(b, a)`` in second-order form (a first-order filter padded with zeros),
    as every simulated Nano17 applies it."""
    b, a = butter(params.filter_order, params.cutoff_hz, fs=1.0 / dt_s)
    if len(b) == 2:  # first order: pad to the second-order form
        b, a = np.append(b, 0.0), np.append(a, 0.0)
    return b, a


class SimForceSensor:
    """A batch of simulated Nano17s (implements :class:`~fingernail.acquisition.devices.ForceSensor`).

    Arrays are component-major: wrenches ``(6, B)``.
    """

    def __init__(self, batch: int, params: SensorParams = SensorParams(), dt_s: float = 1e-3) -> None:
        self.params = params
        self._b, self._a = gauge_filter(params, dt_s)
        self._z1 = np.zeros((6, batch))  # direct-form-II-transposed states
        self._z2 = np.zeros((6, batch))
        self._inv = np.linalg.inv(CALIBRATION_A1)
        self._lsb = 2 * params.adc_range_v / 2 ** params.adc_bits
        self.last = np.zeros((6, batch))

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Reset the filter of the selected sensors (unloaded steady state)."""
        m = slice(None) if mask is None else mask
        self._z1[:, m] = 0.0
        self._z2[:, m] = 0.0
        self.last[:, m] = 0.0

    def measure(self, true_wrench: np.ndarray, noise: np.ndarray) -> np.ndarray:
        """One 1 kHz sample: true wrench ``(6, B)`` → measured wrench ``(6, B)`` (N, N·mm).

        ``noise`` is standard-normal ``(6, B)`` (drawn in bulk by the caller).
        """
        x = self._inv @ true_wrench
        b, a = self._b, self._a
        y = b[0] * x + self._z1
        self._z1 = b[1] * x - a[1] * y + self._z2
        self._z2 = b[2] * x - a[2] * y
        p = self.params
        y = np.round((y + noise * p.noise_v) / self._lsb) * self._lsb
        y = np.minimum(np.maximum(y, -p.adc_range_v), p.adc_range_v)   # the ±10 V input range
        self.last = CALIBRATION_A1 @ y
        return self.last

    def read(self) -> np.ndarray:
        """The latest measured wrench ``(6, B)``."""
        return self.last

    def saturated(self, true_force: np.ndarray, normal_axis: np.ndarray) -> np.ndarray:
        """``(B,)``: the true force ``(3, B)`` exceeds 17 N along the sensor normal or 12 N in shear.

        ``normal_axis`` ``(3,)`` is the unit normal in the sensor frame (z for the index rig).
        """
        fn = normal_axis @ true_force
        sq = (true_force * true_force).sum(0)
        return (np.abs(fn) > self.params.max_normal_N) | (sq - fn * fn > self.params.max_shear_N ** 2)
