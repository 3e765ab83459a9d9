"""The simulated subject at the rig: keeps the flotor in the workspace by following the display.

The restraint only guides the proximal phalanx; the subject must move the finger to keep
the flotor near the workspace centre, watching the display's cross-hairs and circle
(§2.3.2, :mod:`fingernail.display.view`): a dead band of ±1 mm (the green circle) and a
visual-motor reaction delay. The finger pad anchor (see :mod:`.contact`) moves with velocity

    v_a = −g·dz(r(t − τ_r)) + drift + tremor + twitches

where ``r`` is what the subject reads off the display (:func:`~fingernail.display.view.subject_reading`
of the view the page draws for the flotor's position) and ``dz`` removes the dead band.
Fatigue (0 fresh … 1 tired) lowers the following gain
and raises drift, tremor and twitch rate over a session; rest breaks restore part of it.
Per-subject traits (pad stiffness, friction) are drawn once from the subject's own seed so
the same person keeps them across fingers and LEDs.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fingernail.acquisition.sim.contact import ContactParams
from fingernail.display.view import display_view, subject_reading


@dataclass(frozen=True)
class HumanParams:
    """Behaviour at the rig (SI units)."""

    reaction_delay_s: float = 0.25
    follow_gain_per_s: float = 2.0      # GUI following: finger speed per metre of offset
    dead_band_m: float = 1.0e-3         # the green |z| ≤ 1 mm zone (§2.3.2), used on all axes
    max_speed_m_s: float = 0.05
    drift_m_s: float = 0.3e-3           # σ of the slow (OU, 1 s) wandering velocity, fresh
    tremor_m: float = 5e-6              # physiological tremor of a supported finger (≈ 9 Hz)
    tremor_hz: float = 9.0
    twitch_per_min: float = 0.2         # sudden finger movements, fresh
    twitch_m: float = 2.0e-3            # displacement of one twitch (over 50 ms)
    fatigue_gain_loss: float = 0.4      # fraction of follow gain lost when fully tired
    fatigue_noise_gain: float = 1.0     # drift/tremor/twitches multiply by (1 + this·fatigue)


def subject_traits(rng: np.random.Generator, finger: str) -> tuple[ContactParams, HumanParams]:
    """Draw one subject's pad, friction and behaviour (depends only on ``rng``'s seed and finger).

    The pad stiffness/damping vary ±25 % around §2.4.4's estimates; the true static
    friction lies above the grid's conservative μ = 2/3 (§2.5.1: no slip on any finger).
    The thumb pad is a little stiffer and its contact differs (§2.5.2).
    """
    k = 2000.0 * np.exp(rng.normal(0.0, 0.2))
    b = 5.0 * np.exp(rng.normal(0.0, 0.2))
    mu_s = 1.0 + 0.6 * rng.random()   # fingerpad on two-sided tape (§2.3.1)
    if finger == "thumb":
        k *= 1.2
    contact = ContactParams(k_f=k, b_f=b, k_t=k, b_t=b, mu_s=mu_s, mu_k=0.75 * mu_s,
                            d_stiff_m=1.5e-3 * np.exp(rng.normal(0.0, 0.15)))
    human = HumanParams(reaction_delay_s=float(rng.uniform(0.18, 0.32)),
                        follow_gain_per_s=float(rng.uniform(1.5, 3.0)),
                        drift_m_s=float(0.3e-3 * np.exp(rng.normal(0.0, 0.3))),
                        tremor_m=float(5e-6 * np.exp(rng.normal(0.0, 0.3))),
                        tremor_hz=float(rng.uniform(8.0, 11.0)))
    return contact, human


def still_subject(human: HumanParams | None = None) -> HumanParams:
    """A subject who holds perfectly still (controller characterisation)."""
    return replace(human or HumanParams(), follow_gain_per_s=0.0, drift_m_s=0.0, tremor_m=0.0,
                   twitch_per_min=0.0)


def fatigue_at(trajectory: int, per_block: int = 9) -> float:
    """Fatigue (0–1) during trajectory ``trajectory`` (1-based) of a session.

    Rises through each block of ``per_block`` trajectories and is partly relieved by the
    two-minute rest after each block (§4.3.3): 0.6 of the block's rise is recovered, while
    a baseline of 0.15 per completed block stays.
    """
    block, within = divmod(trajectory - 1, per_block)
    return float(min(1.0, 0.15 * block + 0.6 * within / max(per_block - 1, 1)))


class SimSubjects:
    """Anchor motion for a batch of lanes (one subject state per lane), component-major.

    The subject's velocity is recomputed every ``update_every`` ticks (100 Hz by default:
    voluntary motion is below 10 Hz and the ≈ 9 Hz tremor is still resolved) and held.
    """

    def __init__(self, humans: list[HumanParams], fatigue: np.ndarray, rng: np.random.Generator,
                 dt_s: float = 1e-3, update_every: int = 10) -> None:
        B = len(humans)
        self.dt_s = dt_s
        self.every = update_every
        self.dt_u = dt_s * update_every
        f = np.asarray(fatigue, float)
        g = lambda k: np.array([getattr(h, k) for h in humans], float)  # noqa: E731
        noise = 1.0 + g("fatigue_noise_gain") * f
        self.gain = g("follow_gain_per_s") * (1.0 - g("fatigue_gain_loss") * f)
        self.dead = g("dead_band_m")
        self.vmax = g("max_speed_m_s")
        self.drift = g("drift_m_s") * noise
        self.tremor = g("tremor_m") * noise
        self.omega_tremor = 2 * np.pi * g("tremor_hz")
        self.twitch_p = g("twitch_per_min") * noise / 60.0 * self.dt_u
        self.twitch_speed = g("twitch_m") / 0.05
        delay = np.maximum(1, np.round(g("reaction_delay_s") / self.dt_u).astype(int))
        self.D = int(delay.max()) + 1
        self.delay = delay
        self.history = np.zeros((self.D, 3, B))
        self.k = 0
        self.v_drift = np.zeros((3, B))
        self.phase = rng.uniform(0, 2 * np.pi, (3, B))
        self.twitch_left = np.zeros(B)
        self.twitch_v = np.zeros((3, B))
        self.v = np.zeros((3, B))
        self.rng = rng
        self._lanes = np.arange(B)

    def reset(self, mask: np.ndarray) -> None:
        self.history[:, :, mask] = 0.0
        self.v_drift[:, mask] = 0.0
        self.twitch_left[mask] = 0
        self.v[:, mask] = 0.0

    def velocity(self, tick: int, p: np.ndarray, t_s: np.ndarray) -> np.ndarray:
        """Anchor velocity ``(3, B)`` at ``tick`` given the flotor position ``p`` ``(3, B)``."""
        if tick % self.every:
            return self.v
        D = self.D
        self.history[self.k % D] = p
        # the display as it was a reaction time ago, read the way a person reads it
        seen = subject_reading(display_view(self.history[(self.k - self.delay) % D, :, self._lanes].T))
        self.k += 1
        off = np.sign(seen) * np.maximum(np.abs(seen) - self.dead, 0.0)
        v = -self.gain * off
        r = self.rng
        dt = self.dt_u
        # slow wandering: OU velocity with 1 s correlation time
        self.v_drift += -self.v_drift * dt + self.drift * np.sqrt(2 * dt) * r.standard_normal(self.v_drift.shape)
        v += self.v_drift
        # tremor as a velocity: d/dt (A sin ωt)
        v += self.tremor * self.omega_tremor * np.cos(self.omega_tremor * t_s + self.phase)
        start = (self.twitch_left <= 0) & (r.random(self.twitch_left.shape) < self.twitch_p)
        if start.any():
            d = r.standard_normal((3, int(start.sum())))
            self.twitch_v[:, start] = d / np.linalg.norm(d, axis=0) * self.twitch_speed[start]
            self.twitch_left[start] = 0.05
        active = self.twitch_left > 0
        if active.any():
            v += self.twitch_v * active
            self.twitch_left -= dt
        speed = np.sqrt((v * v).sum(0))
        self.v = v * np.minimum(1.0, self.vmax / np.maximum(speed, 1e-12))
        return self.v
