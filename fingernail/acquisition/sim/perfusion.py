"""Hemodynamic state and physiological nuisance of nail-bed colour.

Force-driven blood displacement
-------------------------------
Blood takes 0.1–0.4 s to leave or refill the tissue after the load changes, so colour
responds to a low-pass filtered force rather than the instantaneous one. The state is
the lagged ("effective") force seen by two tissue groups: ``nail`` (the nail bed) and
``skin`` (the surrounding skin), each with its own time constant from the subject.

Hysteresis (slow pooling): besides the fast lag, a fraction ``slow_weight`` (κ) of the
blood displacement follows the force with a slow time constant ``slow_tau_s`` (seconds
to tens of seconds: creep of the fingertip pulp and interstitial-fluid shift under held
load). Colour sees ``(1 − κ) y_fast + κ y_slow`` (:attr:`Perfusion.colour_force_N`), so
the same force reached from different histories gives slightly different colour, the
difference decaying as ``exp(−t / slow_tau_s)``; held for a long time both reach ``f``.

Each filter ``tau dy/dt = f - y`` is discretised exactly for piecewise-constant input
(zero-order hold, each sample held for ``dt_s``): ``y[k] = a y[k-1] + (1 - a) f[k]``,
``a = exp(-dt/tau)``, run with :func:`scipy.signal.lfilter` (no Python loop over samples).

Cardiac pulsation and vasomotion (:class:`Physiology`)
------------------------------------------------------
Independent of force, the blood volume of the nail bed and skin pulses with the heartbeat
(photoplethysmography, PPG) and drifts with vasomotion (0.01–0.1 Hz). Both are
deterministic functions of session time ``t_s`` with subject-seeded rate, phases and
amplitudes, so no state is needed and the same seed gives the same image. They are
expressed as ``v(t)``, the relative change of green reflectance of fully perfused tissue
(positive = more blood = darker); the camera applies ``−v(t) · w_c · R_c(x) · p(x) · b(x)``
with channel weights ``w_c`` (green 1, blue and red weaker), rest reflectance ``R``,
perfusion fraction ``p`` (nail bed 1, dorsal skin less, free margin 0) and the local
remaining blood fraction ``b`` (1 − the blanching of the force-response maps).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter

GROUPS = ("nail", "skin")


# ----------------------------------------------------------------------------- pulse shape

def _vm(u: np.ndarray, mu: float, kappa: float) -> np.ndarray:
    return np.exp(kappa * (np.cos(2 * np.pi * (u - mu)) - 1.0))


def _raw_pulse(u: np.ndarray) -> np.ndarray:
    # textbook finger PPG volume pulse (Allen 2007, Physiol. Meas. 28 R1): fast systolic
    # upstroke peaking ~18 % into the cycle, dicrotic shoulder near 50 %, slow diastolic
    # decay; the time warp (monotone, 0.14·2π < 1) makes the rise faster than the fall
    w = u + 0.14 * np.sin(2 * np.pi * u)
    return _vm(w, 0.3, 1.3) + 0.12 * _vm(w, 0.5, 14.0)


_U = np.arange(4096) / 4096.0
_RAW = _raw_pulse(_U)
_PULSE_MEAN, _PULSE_PTP = float(_RAW.mean()), float(np.ptp(_RAW))


def pulse_waveform(u: np.ndarray) -> np.ndarray:
    """Zero-mean PPG blood-volume waveform of peak-to-peak 1 at cycle fraction ``u`` (period 1)."""
    return (_raw_pulse(np.asarray(u, float)) - _PULSE_MEAN) / _PULSE_PTP


@dataclass(frozen=True)
class Physiology:
    """One subject's cardiac pulsation and vasomotion, deterministic in time.

    Attributes
    ----------
    heart_rate_hz :
        Mean heart rate, Hz.
    hrv_amp, hrv_freq_hz, hrv_phase_rad :
        ``(2,)`` fractional heart-rate modulation (respiratory sinus arrhythmia, Mayer
        wave), its frequencies and phases: ``HR(t) = HR0 (1 + Σ a_j cos(2π f_j t + ψ_j))``.
    pulse_phase_rad :
        Cardiac phase at ``t = 0``.
    pulse_ptp :
        Peak-to-peak relative green-reflectance modulation of fully perfused tissue (0 = off).
    pulse_rgb :
        Relative modulation per channel (green 1).
    vaso_amp, vaso_freq_hz, vaso_phase_rad :
        ``(2, n)`` vasomotion components per tissue group (nail, skin): amplitude (relative
        green reflectance), frequency (0.01–0.1 Hz) and phase.
    drift_amp, drift_tau_s :
        Session-long drift: the blood the tissue loses as the fingertip cools and its vessels
        constrict, ``−drift_amp (1 − exp(−t/τ))`` in relative green reflectance (0 = off).
    """

    heart_rate_hz: float = 1.2
    hrv_amp: np.ndarray = field(default_factory=lambda: np.zeros(2))
    hrv_freq_hz: np.ndarray = field(default_factory=lambda: np.array([0.25, 0.1]))
    hrv_phase_rad: np.ndarray = field(default_factory=lambda: np.zeros(2))
    pulse_phase_rad: float = 0.0
    pulse_ptp: float = 0.0
    pulse_rgb: np.ndarray = field(default_factory=lambda: np.array([0.35, 1.0, 0.55]))
    vaso_amp: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    vaso_freq_hz: np.ndarray = field(default_factory=lambda: np.full((2, 3), 0.03))
    vaso_phase_rad: np.ndarray = field(default_factory=lambda: np.zeros((2, 3)))
    drift_amp: float = 0.0
    drift_tau_s: float = 1800.0

    def cardiac_phase(self, t_s: np.ndarray | float) -> np.ndarray:
        """Cardiac phase (rad), the integral of the modulated heart rate (exact)."""
        t = np.asarray(t_s, float)
        w = 2 * np.pi * np.asarray(self.hrv_freq_hz, float)
        mod = np.zeros_like(t)
        for a, wj, ps in zip(self.hrv_amp, w, self.hrv_phase_rad):
            mod = mod + a / wj * (np.sin(wj * t + ps) - np.sin(ps))
        return self.pulse_phase_rad + 2 * np.pi * self.heart_rate_hz * (t + mod)

    def pulse(self, t_s: np.ndarray | float) -> np.ndarray:
        """Cardiac blood-volume signal: relative green reflectance change (more blood > 0)."""
        if self.pulse_ptp == 0.0:
            return np.zeros_like(np.asarray(t_s, float))
        u = self.cardiac_phase(t_s) / (2 * np.pi)
        return self.pulse_ptp * pulse_waveform(u % 1.0)

    def vasomotion(self, t_s: np.ndarray | float) -> np.ndarray:
        """``(2, ...)`` vasomotion signal of the nail and skin groups (relative green reflectance)."""
        t = np.asarray(t_s, float)
        a = np.asarray(self.vaso_amp, float)[..., None]
        ph = 2 * np.pi * np.asarray(self.vaso_freq_hz, float)[..., None] * t.reshape(-1) \
            + np.asarray(self.vaso_phase_rad, float)[..., None]
        return (a * np.sin(ph)).sum(axis=1).reshape((2,) + t.shape)

    def drift(self, t_s: np.ndarray | float) -> np.ndarray:
        """Session-long vasoconstriction (less blood < 0), relative green reflectance."""
        t = np.asarray(t_s, float)
        return -self.drift_amp * (1.0 - np.exp(-np.maximum(t, 0.0) / self.drift_tau_s))

    def blood_signal(self, t_s: float) -> np.ndarray:
        """``(2,)`` total physiological signal ``v(t)`` of the nail and skin groups."""
        return float(self.pulse(t_s)) + float(self.drift(t_s)) + self.vasomotion(float(t_s))


def draw_physiology(rng: np.random.Generator, params) -> Physiology:
    """Draw a subject's :class:`Physiology` from ``SubjectParams`` (fixed draw order).

    All values are drawn even when an effect is switched off, so switching one effect
    does not change the others.
    """
    P = params
    hr = rng.uniform(*P.heart_rate_bpm_range) / 60.0
    hrv_amp = np.array([rng.uniform(*P.rsa_frac_range), rng.uniform(*P.mayer_frac_range)])
    hrv_freq = np.array([rng.uniform(*P.respiration_hz_range), rng.normal(0.1, 0.01)])
    hrv_phase = rng.uniform(0, 2 * np.pi, 2)
    phase0 = rng.uniform(0, 2 * np.pi)
    ptp = rng.uniform(*P.pulse_ptp_range)
    n = 3
    lo, hi = P.vasomotion_band_hz
    vfreq = np.exp(rng.uniform(np.log(lo), np.log(hi), (2, n)))
    vphase = rng.uniform(0, 2 * np.pi, (2, n))
    share = rng.dirichlet(np.ones(n), 2)                       # power split between components
    rms = rng.uniform(*P.vasomotion_rms_range, 2) * np.array([1.0, P.vasomotion_skin_ratio])
    vamp = np.sqrt(2.0 * share) * rms[:, None]                 # Σ a²/2 = rms²
    drift_amp = rng.uniform(*P.session_drift_range)            # drawn last: earlier draws unchanged
    drift_tau = rng.uniform(*P.session_drift_tau_s_range)
    return Physiology(
        heart_rate_hz=float(hr), hrv_amp=hrv_amp, hrv_freq_hz=hrv_freq, hrv_phase_rad=hrv_phase,
        pulse_phase_rad=float(phase0), pulse_ptp=float(ptp) if P.cardiac_pulse else 0.0,
        pulse_rgb=np.asarray(P.pulse_rgb, float),
        vaso_amp=vamp if P.vasomotion else np.zeros((2, n)), vaso_freq_hz=vfreq, vaso_phase_rad=vphase,
        drift_amp=float(drift_amp) if P.session_drift else 0.0, drift_tau_s=float(drift_tau))


# ----------------------------------------------------------------------------- state

def _zeros23() -> np.ndarray:
    return np.zeros((2, 3))


@dataclass(frozen=True)
class Perfusion:
    """Lagged force per tissue group (fast lag and slow pooling).

    Attributes
    ----------
    tau_s :
        ``(2,)`` fast time constants of the ``nail`` and ``skin`` groups, seconds.
    force_eff_N :
        ``(2, 3)`` fast lagged force per group, N, force frame of §1.1.
    slow_tau_s :
        ``(2,)`` slow (pooling / tissue creep) time constants, seconds.
    slow_weight :
        ``(2,)`` fraction κ of the colour response that follows the slow filter (0 = off).
    slow_eff_N :
        ``(2, 3)`` slowly lagged force per group, N.
    """

    tau_s: np.ndarray
    force_eff_N: np.ndarray = field(default_factory=_zeros23)
    slow_tau_s: np.ndarray = field(default_factory=lambda: np.full(2, 10.0))
    slow_weight: np.ndarray = field(default_factory=lambda: np.zeros(2))
    slow_eff_N: np.ndarray = field(default_factory=_zeros23)

    @property
    def colour_force_N(self) -> np.ndarray:
        """``(2, 3)`` force the colour responds to: ``(1 − κ) y_fast + κ y_slow`` per group."""
        k = np.asarray(self.slow_weight, float)[:, None]
        return (1.0 - k) * self.force_eff_N + k * self.slow_eff_N

    @staticmethod
    def _slow(subject) -> tuple[np.ndarray, np.ndarray]:
        tau = np.asarray(getattr(subject, "slow_tau_s", np.full(2, 10.0)), float).copy()
        w = np.asarray(getattr(subject, "slow_weight", np.zeros(2)), float).copy()
        return tau, w

    @classmethod
    def initial(cls, subject) -> "Perfusion":
        """Rested state of ``subject`` (no load for a long time)."""
        tau, w = cls._slow(subject)
        return cls(tau_s=np.asarray(subject.tau_s, float).copy(), force_eff_N=np.zeros((2, 3)),
                   slow_tau_s=tau, slow_weight=w, slow_eff_N=np.zeros((2, 3)))

    @classmethod
    def settled(cls, subject, force_N: np.ndarray) -> "Perfusion":
        """State after ``force_N`` has been held for much longer than both lags."""
        f = np.asarray(force_N, float).reshape(3)
        tau, w = cls._slow(subject)
        return cls(tau_s=np.asarray(subject.tau_s, float).copy(), force_eff_N=np.tile(f, (2, 1)),
                   slow_tau_s=tau, slow_weight=w, slow_eff_N=np.tile(f, (2, 1)))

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
        taus = np.concatenate([self.tau_s, self.slow_tau_s])          # 4 filters
        state = np.vstack([self.force_eff_N, self.slow_eff_N])        # (4, 3)
        if f.shape == (3,):
            a = np.exp(-dt_s / taus)[:, None]
            y = a * state + (1.0 - a) * f[None, :]
        else:
            if f.ndim != 2 or f.shape[1] != 3:
                raise ValueError(f"forces_N must be (3,) or (n, 3), got shape {f.shape}")
            if len(f) == 0:
                return self
            y = np.empty((4, 3))
            for g, tau in enumerate(taus):  # four filters, not a loop over samples
                a = np.exp(-dt_s / tau)
                out, _ = lfilter([1.0 - a], [1.0, -a], f, axis=0, zi=(a * state[g])[None, :])
                y[g] = out[-1]
        return Perfusion(self.tau_s, y[:2], self.slow_tau_s, self.slow_weight, y[2:])
