"""Hemodynamic state: colour follows force with a first-order lag (issue 3).

Blood takes 0.1–0.4 s to leave or refill the tissue after the load changes, so colour
responds to a low-pass filtered force rather than the instantaneous one. The state is
the lagged ("effective") force seen by two tissue groups: ``nail`` (the nail bed) and
``skin`` (the surrounding skin), each with its own time constant from the subject.

The filter ``tau dy/dt = f - y`` is discretised exactly for piecewise-constant input
(zero-order hold, each sample held for ``dt_s``): ``y[k] = a y[k-1] + (1 - a) f[k]``,
``a = exp(-dt/tau)``, run with :func:`scipy.signal.lfilter` (no Python loop over samples).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter

GROUPS = ("nail", "skin")


@dataclass(frozen=True)
class Perfusion:
    """Lagged force per tissue group.

    Attributes
    ----------
    tau_s :
        ``(2,)`` time constants of the ``nail`` and ``skin`` groups, seconds.
    force_eff_N :
        ``(2, 3)`` effective (lagged) force per group, N, force frame of §1.1.
    """

    tau_s: np.ndarray
    force_eff_N: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))

    @classmethod
    def initial(cls, subject) -> "Perfusion":
        """Rested state of ``subject`` (no load for a long time)."""
        return cls(tau_s=np.asarray(subject.tau_s, float).copy(), force_eff_N=np.zeros((2, 3)))

    @classmethod
    def settled(cls, subject, force_N: np.ndarray) -> "Perfusion":
        """State after ``force_N`` has been held for much longer than the lag."""
        f = np.asarray(force_N, float).reshape(3)
        return cls(tau_s=np.asarray(subject.tau_s, float).copy(), force_eff_N=np.tile(f, (2, 1)))

    def advance(self, forces_N: np.ndarray, dt_s: float) -> "Perfusion":
        """State after the force trace ``forces_N``.

        Parameters
        ----------
        forces_N :
            ``(n, 3)`` samples, each held for ``dt_s`` seconds (e.g. the rig's 1 kHz
            trace), or one ``(3,)`` force held for ``dt_s``.
        dt_s :
            Sample spacing (or hold time), seconds, ``>= 0``.
        """
        f = np.asarray(forces_N, float)
        if dt_s < 0 or not np.isfinite(dt_s):
            raise ValueError(f"dt_s must be a finite number >= 0, got {dt_s}")
        if f.shape == (3,):
            a = np.exp(-dt_s / self.tau_s)[:, None]
            y = a * self.force_eff_N + (1.0 - a) * f[None, :]
            return Perfusion(self.tau_s, y)
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"forces_N must be (3,) or (n, 3), got shape {f.shape}")
        if len(f) == 0:
            return self
        y = np.empty((2, 3))
        for g, tau in enumerate(self.tau_s):  # two groups, not a loop over samples
            a = np.exp(-dt_s / tau)
            out, _ = lfilter([1.0 - a], [1.0, -a], f, axis=0, zi=(a * self.force_eff_N[g])[None, :])
            y[g] = out[-1]
        return Perfusion(self.tau_s, y)
