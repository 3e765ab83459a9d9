"""A second rig: the subject presses to target forces on a fixed six-axis force sensor.

Most labs that would use fingernail imaging have a force sensor and a camera, not a
magnetic-levitation rig. Before the automated rig, the Utah group (and later groups: a load
cell under the finger, constrained grasps) calibrated by showing the subject a target force
and the current force and asking them to press to it (§2.2.2). :class:`FixedSensorRig` is that
rig as a :class:`~fingernail.acquisition.devices.ForceRig` without a flotor: the "desired
force" the trajectory runner hands it is the target the display shows, the *subject* is the
controller, and the plate never moves (pose and coil command are logged as zeros). The
trajectory runner's capture rule is the same — an image once the force has been held within
tolerance, then the coloration wait — with the tolerances and timings of a person
(:data:`PRESS_TRAJECTORY`).

The simulated subject (:class:`PressParams`, one draw per person from :func:`press_traits`)
has the limits §2.2.2 lists:

- **reaction time**: the subject acts on the display as it was ``reaction_delay_s`` ago
  (visual-motor reaction to a changed target ≈ 0.2–0.3 s; the fourth difficulty of §2.2.2);
- **visual force tracking**: the intended force moves towards the seen target at rate
  ``1 / tracking_time_constant_s`` of the seen error (isometric fingertip force reaches a new
  level in about a second under visual feedback);
- **two directions at once** ("independently controlling normal force and shear force was
  nearly impossible"): the corrective effort is shared between the normal and the shear
  error in proportion to their squares, each keeping at least ``attention_floor``; and pressing
  pushes the pad distally, ``shear_coupling`` newtons of shear per newton of normal force,
  which the subject must cancel through the shear channel;
- **force noise**: signal-dependent, σ = ``noise_cv``·|F| + ``noise_floor_N`` (coefficient of
  variation of steady isometric finger force with visual feedback ≈ 1–3 %, Slifkin & Newell
  1999, Jones, Hamilton & Wolpert 2002), as a 0.1 s Ornstein–Uhlenbeck fluctuation, plus the
  ≈ 9 Hz physiological tremor;
- **fatigue with time and force** ("after a few minutes, it became increasingly difficult to
  maintain the level of force, especially at large shear and normal force combinations"):
  fatigue (0 fresh … 1 exhausted) grows as ``(|F| / fatigue_force_N)² / fatigue_time_s`` —
  superlinear in force, as endurance falls steeply with the fraction of maximal force held
  (Rohmert 1960) — and recovers with time constant ``recovery_time_s`` while the finger is
  unloaded (gaps, rests); it lowers the tracking rate and raises the noise, as the maglev
  subject's fatigue does (:mod:`.human`).

The pad cannot pull on the plate (F_z ≤ 0) and slips when the shear exceeds the static
friction cone (it then slides at the kinetic limit). The sensor is the Nano17 of
:mod:`.sensor` (gauge filter, noise, 16-bit quantisation), mounted with its frame the data
frame for either finger.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from fingernail.acquisition.devices import TickBlock
from fingernail.acquisition.sim.sensor import CALIBRATION_A1, SensorParams, gauge_filter
from fingernail.acquisition.trajectory import TrajectoryParams

DT_S = 1e-3
CONTACT_HEIGHT_MM = 5.0
"""The pad touches the plate this far above the sensor's origin (the lever of its torques)."""

PRESS_TRAJECTORY = TrajectoryParams(ramp_s=0.5, max_ramp_N_per_s=2.0, lead_in_s=1.0, settle_abs_N=0.2,
                                    settle_rel=0.05, force_window_s=0.3, settle_filter_s=0.1,
                                    coloration_wait_s=0.3, target_timeout_s=8.0, end_hold_s=0.5,
                                    target_margin_N=0.1, contact_preload_N=0.1, reset_s=(5.0, 15.0),
                                    max_retries=3)
"""Timing of a person pressing to targets: the display moves the target at ≤ 2 N/s (a person
cannot follow the maglev's 0.1 s ramps), an image once the 0.1 s-smoothed force has been within
max(0.2 N, 5 %) of the target for 0.3 s (four times the maglev's tolerance: a person's force
noise is ≈ 2 % of the force), a target not reached in 8 s captured anyway and flagged
unsettled; a saturated sensor is re-zeroed in 5–15 s."""


@dataclass(frozen=True)
class PressParams:
    """One person pressing on a fixed sensor (SI units; see the module docstring)."""

    reaction_delay_s: float = 0.25
    tracking_time_constant_s: float = 0.4
    attention_floor: float = 0.2
    shear_coupling: float = 0.25
    noise_cv: float = 0.02
    noise_floor_N: float = 0.02
    noise_time_s: float = 0.1
    tremor_N: float = 0.005
    tremor_hz: float = 9.0
    fatigue_force_N: float = 4.0
    fatigue_time_s: float = 1200.0
    recovery_time_s: float = 90.0
    fatigue_gain_loss: float = 0.5
    fatigue_noise_gain: float = 1.0
    mu_s: float = 1.3
    mu_k: float = 1.0

    def as_dict(self) -> dict:
        return asdict(self)


def press_traits(rng: np.random.Generator, finger: str, mu_s: float | None = None) -> PressParams:
    """Draw one person's pressing behaviour (from the subject's own seed: the same person keeps
    it across LEDs). ``mu_s``: the pad's static friction (default drawn as :func:`.human.subject_traits` does)."""
    mu = float(1.0 + 0.6 * rng.random()) if mu_s is None else float(mu_s)
    return PressParams(reaction_delay_s=float(rng.uniform(0.18, 0.32)),
                       tracking_time_constant_s=float(rng.uniform(0.3, 0.55)),
                       shear_coupling=float(rng.uniform(0.15, 0.35)) * (0.8 if finger == "thumb" else 1.0),
                       noise_cv=float(0.02 * np.exp(rng.normal(0.0, 0.3))),
                       tremor_N=float(0.005 * np.exp(rng.normal(0.0, 0.3))),
                       tremor_hz=float(rng.uniform(8.0, 11.0)),
                       fatigue_time_s=float(1200.0 * np.exp(rng.normal(0.0, 0.3))),
                       mu_s=mu, mu_k=0.75 * mu)


class FixedSensorRig:
    """``B`` fixed force sensors, each with a simulated person pressing on it (a
    :class:`~fingernail.acquisition.devices.ForceRig` with no flotor).

    A session runs its trajectories one after another on one lane (fatigue carries from one
    to the next; :meth:`rest` between them lets it recover).

    Parameters
    ----------
    finger
        ``index`` or ``thumb``.
    people
        One :class:`PressParams` per lane.
    rng
        The generator of every noise draw.
    sensor
        The force sensor.
    """

    def __init__(self, finger: str, people: list[PressParams], rng: np.random.Generator,
                 sensor: SensorParams | None = None) -> None:
        self.finger = finger
        self.people = list(people)
        self.B = B = len(self.people)
        self.rng = rng
        self.sensor = sensor or SensorParams()
        g = lambda k: np.array([getattr(p, k) for p in self.people], float)  # noqa: E731
        self._delay = np.maximum(1, np.round(g("reaction_delay_s") / DT_S)).astype(np.int64)
        self._D = int(self._delay.max()) + 1
        # per lane: rate, attention floor, coupling, cv, floor, 1/τ_noise, tremor, ω, μs, μk,
        # fatigue force, fatigue time, fatigue gain loss, fatigue noise gain
        self._prm = np.stack([1.0 / g("tracking_time_constant_s"), g("attention_floor"), g("shear_coupling"),
                              g("noise_cv"), g("noise_floor_N"), 1.0 / g("noise_time_s"), g("tremor_N"),
                              2 * np.pi * g("tremor_hz"), g("mu_s"), g("mu_k"), g("fatigue_force_N"),
                              g("fatigue_time_s"), g("fatigue_gain_loss"), g("fatigue_noise_gain")])
        self._recovery_s = g("recovery_time_s")
        s = self.sensor
        self._sens = np.array([s.noise_v, 2 * s.adc_range_v / 2 ** s.adc_bits, s.adc_range_v, s.max_normal_N,
                               s.max_shear_N, CONTACT_HEIGHT_MM])
        b, a = gauge_filter(s, DT_S)
        self._filt = np.concatenate([b, a[1:]])
        self._inv = np.linalg.inv(CALIBRATION_A1)
        self.fatigue = np.zeros(B)
        self._u = np.zeros((3, B))
        self._ou = np.zeros((3, B))
        self._z = np.zeros((2, 6, B))
        self._hist = np.zeros((self._D, 6, B))       # what the display showed: measured force, target
        self._k = np.zeros(1, np.int64)
        self._clock = np.zeros(1)
        self._phase = rng.uniform(0, 2 * np.pi, (3, B))
        self.place_finger(np.ones(B, bool), 0.0)

    # ------------------------------------------------------------------ ForceRig
    n_lanes = property(lambda self: self.B)
    dt_s = DT_S

    def settings(self) -> dict:
        """``session.json``'s ``rig``: the kind of rig, its sensor and the simulated people."""
        return {"kind": "fixed_sensor", "control_rate_hz": 1.0 / DT_S, "sensor": asdict(self.sensor),
                "contact_height_mm": CONTACT_HEIGHT_MM, "people": [p.as_dict() for p in self.people]}

    def place_finger(self, lanes: np.ndarray | None = None, preload_N: float = 0.0) -> None:
        """The subject rests the finger on the plate with ``preload_N`` and no shear (the sensor
        is re-zeroed: its filter starts from rest)."""
        m = np.ones(self.B, bool) if lanes is None else np.asarray(lanes, bool)
        c = self._prm[2, m]
        self._u[:, m] = np.stack([np.zeros(m.sum()), -c * preload_N, np.full(m.sum(), -preload_N)])
        self._ou[:, m] = 0.0
        self._z[:, :, m] = 0.0
        rest = np.zeros((6, int(m.sum())))
        rest[2] = -preload_N
        rest[5] = -preload_N
        self._hist[:, :, m] = rest[None]

    def rest(self, seconds: float) -> None:
        """The finger is unloaded for ``seconds`` (a gap or a rest between trajectories): fatigue recovers."""
        self.fatigue *= np.exp(-float(seconds) / self._recovery_s)

    def run(self, desired_N: np.ndarray, driven: np.ndarray,
            desired_angles_rad: np.ndarray | None = None) -> TickBlock:
        """The subject presses towards the displayed targets ``(n, 3, B)`` (data frame, N) for up to
        ``n`` ticks; stops after the first tick on which a ``driven`` lane saturates the sensor."""
        if desired_angles_rad is not None:
            raise ValueError("a fixed force sensor has no flotor angles to drive")
        desired = np.ascontiguousarray(desired_N, float)
        B = self.B
        if desired.ndim != 3 or desired.shape[1:] != (3, B):
            raise ValueError(f"desired forces must be (n, 3, {B}), got shape {desired.shape}")
        n = desired.shape[0]
        drv = np.ascontiguousarray(np.broadcast_to(np.asarray(driven, bool), (B,)))
        noise = self.rng.standard_normal((n, 9, B))
        wrench = np.empty((n, 6, B))
        force = np.empty((n, 3, B))
        sat, slip = np.zeros((n, B), bool), np.zeros((n, B), bool)
        m = _press_block(desired, drv, noise, self._prm, self._delay, self._sens, self._filt, self._inv,
                         CALIBRATION_A1, self.fatigue, self._u, self._ou, self._z, self._hist, self._k,
                         self._clock, self._phase, wrench, force, sat, slip)
        zeros = np.zeros((m, 6, B))
        return TickBlock(zeros, zeros.copy(), wrench[:m], np.zeros((m, B), bool), sat[:m], force[:m], slip[:m],
                         np.zeros((3, B)))


@njit(cache=True)
def _press_block(desired, driven, noise, prm, delay, sens, filt, inv, cal, fatigue, u, ou, z, hist, kk, clock,
                 phase, wrench, force, sat, slip):
    """Ticks of the people pressing and the sensors measuring; returns the ticks run (see the
    module docstring for the model). Changes the state arrays in place."""
    n, _, B = desired.shape
    D = hist.shape[0]
    dt = 1e-3
    noise_v, lsb, vmax, max_n, max_s, h = sens[0], sens[1], sens[2], sens[3], sens[4], sens[5]
    b0, b1, b2, a1, a2 = filt[0], filt[1], filt[2], filt[3], filt[4]
    w = np.empty(6)
    x = np.empty(6)
    y = np.empty(6)
    for i in range(n):
        k = kk[0]
        t = clock[0]
        stop = False
        for b in range(B):
            rate, floor_a, coup, cv, nfloor, inv_tau = prm[0, b], prm[1, b], prm[2, b], prm[3, b], prm[4, b], prm[5, b]
            trem, omega, mu_s, mu_k = prm[6, b], prm[7, b], prm[8, b], prm[9, b]
            f_fat, t_fat, loss, ngain = prm[10, b], prm[11, b], prm[12, b], prm[13, b]
            phi = fatigue[b]
            # what the display showed a reaction time ago: the measured force and the target
            r = (k - delay[b]) % D
            e0 = hist[r, 3, b] - hist[r, 0, b]
            e1 = hist[r, 4, b] - hist[r, 1, b]
            e2 = hist[r, 5, b] - hist[r, 2, b]
            en2 = e2 * e2
            es2 = e0 * e0 + e1 * e1
            an = en2 / (en2 + es2 + 1e-6)
            an = min(max(an, floor_a), 1.0 - floor_a)
            g = rate * (1.0 - loss * phi)
            u[0, b] += dt * g * (1.0 - an) * e0
            u[1, b] += dt * g * (1.0 - an) * e1
            u[2, b] = min(u[2, b] + dt * g * an * e2, 0.0)     # a finger presses, never pulls
            # the force on the plate: pressing pushes the pad distally, plus noise and tremor
            f0 = u[0, b]
            f1 = u[1, b] - coup * u[2, b]
            f2 = u[2, b]
            mag = np.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
            sigma = (cv * mag + nfloor) * (1.0 + ngain * phi)
            a_ou = dt * inv_tau
            s_ou = sigma * np.sqrt(2.0 * a_ou)
            for c in range(3):
                ou[c, b] += -a_ou * ou[c, b] + s_ou * noise[i, c, b]
            f0 += ou[0, b] + trem * np.sin(omega * t + phase[0, b])
            f1 += ou[1, b] + trem * np.sin(omega * t + phase[1, b])
            f2 = min(f2 + ou[2, b] + trem * np.sin(omega * t + phase[2, b]), 0.0)
            # the static friction cone: beyond it the pad slides at the kinetic limit
            fn = -f2
            fs = np.sqrt(f0 * f0 + f1 * f1)
            slipping = fs > mu_s * fn
            if slipping and fs > 0.0:
                scale = mu_k * fn / fs
                f0 *= scale
                f1 *= scale
            slip[i, b] = slipping
            force[i, 0, b] = f0
            force[i, 1, b] = f1
            force[i, 2, b] = f2
            mag = np.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
            fatigue[b] = min(1.0, phi + dt * (mag / f_fat) ** 2 / t_fat)
            # the Nano17: gauge voltages (eq. A.1 inverted), filter, noise, 16-bit quantisation
            w[0], w[1], w[2] = f0, f1, f2
            w[3], w[4], w[5] = -h * f1, h * f0, 0.0           # τ = r × F, r = (0, 0, h) mm
            for c in range(6):
                acc = 0.0
                for j in range(6):
                    acc += inv[c, j] * w[j]
                x[c] = acc
            for c in range(6):
                yc = b0 * x[c] + z[0, c, b]
                z[0, c, b] = b1 * x[c] - a1 * yc + z[1, c, b]
                z[1, c, b] = b2 * x[c] - a2 * yc
                q = np.round((yc + noise[i, 3 + c, b] * noise_v) / lsb) * lsb
                y[c] = min(max(q, -vmax), vmax)
            for c in range(6):
                acc = 0.0
                for j in range(6):
                    acc += cal[c, j] * y[j]
                wrench[i, c, b] = acc
            sat[i, b] = fn > max_n or fs > max_s
            kw = k % D
            for c in range(3):
                hist[kw, c, b] = wrench[i, c, b]
                hist[kw, 3 + c, b] = desired[i, c, b]
            if sat[i, b] and driven[b]:
                stop = True
        kk[0] = k + 1
        clock[0] = t + dt
        if stop:
            return i + 1
    return n
