"""The simulated finger camera's nuisance effects, each with one magnitude knob (the
sensitivity study: which physics limits force prediction).

Every effect maps a session configuration and a magnitude ``m`` to a new configuration: ``m = 0``
switches the effect off, ``1`` is its nominal (documented) size, ``2`` twice it. Only the one
effect changes; every other effect keeps its nominal size, and the subject's anatomy and the
rig's trajectories stay the same (they come from the same seeds).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from fingernail.acquisition.sim.session import SessionConfig, default_camera


def _scaled(pair: tuple[float, float], m: float) -> tuple[float, float]:
    return (pair[0] * m, pair[1] * m)


def _subject(cfg: SessionConfig, **changes) -> SessionConfig:
    return replace(cfg, subject_params=replace(cfg.subject_params, **changes))


def _cam(cfg: SessionConfig):
    return cfg.camera if cfg.camera is not None else default_camera()


def _camera(cfg: SessionConfig, **changes) -> SessionConfig:
    return replace(cfg, camera=replace(_cam(cfg), **changes))


def _cardiac_pulse(cfg: SessionConfig, m: float) -> SessionConfig:
    p = cfg.subject_params
    return _subject(cfg, cardiac_pulse=p.cardiac_pulse and m > 0, pulse_ptp_range=_scaled(p.pulse_ptp_range, m))


def _vasomotion(cfg: SessionConfig, m: float) -> SessionConfig:
    p = cfg.subject_params
    return _subject(cfg, vasomotion=p.vasomotion and m > 0, vasomotion_rms_range=_scaled(p.vasomotion_rms_range, m))


def _slow_pooling(cfg: SessionConfig, m: float) -> SessionConfig:
    p = cfg.subject_params
    return _subject(cfg, slow_pooling=p.slow_pooling and m > 0, slow_weight_range=_scaled(p.slow_weight_range, m))


def _finger_motion(cfg: SessionConfig, m: float) -> SessionConfig:
    return replace(cfg, finger_motion=replace(cfg.finger_motion, enabled=cfg.finger_motion.enabled and m > 0,
                                              scale=cfg.finger_motion.scale * m))


def _lighting_drift(cfg: SessionConfig, m: float) -> SessionConfig:
    return _camera(cfg, drift_amplitude=_scaled(_cam(cfg).drift_amplitude, m))


def _sensor_noise(cfg: SessionConfig, m: float) -> SessionConfig:
    # m scales both noise standard deviations: read noise σ, and the shot noise's √(K · signal)
    cam = _cam(cfg)
    return _camera(cfg, read_noise_dn=cam.read_noise_dn * m, shot_dn_per_e=cam.shot_dn_per_e * m * m)


def _glare(cfg: SessionConfig, m: float) -> SessionConfig:
    # nominal: the specular highlights as the default camera has them
    return _camera(cfg, glare=m > 0, glare_gain=m)


def _session_drift(cfg: SessionConfig, m: float) -> SessionConfig:
    # nominal: the drift on, as in the default simulation
    p = cfg.subject_params
    return _subject(cfg, session_drift=m > 0, session_drift_range=_scaled(p.session_drift_range, m))


def _placement(cfg: SessionConfig, m: float) -> SessionConfig:
    # nominal: a new placement at every trajectory, as in the default simulation
    return replace(cfg, placement=replace(cfg.placement, enabled=m > 0, scale=m))


def _response_variability(cfg: SessionConfig, m: float) -> SessionConfig:
    # how much each pixel also answers the other two force directions (fig 4.5)
    p = cfg.subject_params
    return _subject(cfg, cross_weight_sd_per_N=p.cross_weight_sd_per_N * m)


@dataclass(frozen=True)
class Effect:
    """One nuisance effect: what it is and how a magnitude changes a session configuration."""

    name: str
    description: str
    apply: Callable[[SessionConfig, float], SessionConfig]
    blanching: tuple[str, ...] = ("drawn", "contact")   # the blanching models it has a meaning in

    def applies(self, cfg: SessionConfig) -> bool:
        """Whether the effect exists in ``cfg``'s simulation (its knob changes something)."""
        return self.applies_to(cfg.subject_params.blanching)

    def applies_to(self, blanching: str) -> bool:
        """Whether the effect exists under the blanching model ``blanching``."""
        return blanching in self.blanching


EFFECTS: dict[str, Effect] = {e.name: e for e in (
    Effect("cardiac_pulse", "cardiac pulsation of the tissue's blood volume (PPG depth 0.5–1.5 % in green)",
           _cardiac_pulse),
    Effect("vasomotion", "vasomotion: 0.01–0.1 Hz wander of blood volume (0.5–1.5 % RMS in green)", _vasomotion),
    Effect("slow_pooling", "slow pooling: a 5–30 s share (8–20 %) of the blood displaced by the force",
           _slow_pooling),
    Effect("finger_motion", "the finger's motion in the image as the subject moves it at the rig",
           _finger_motion),
    Effect("lighting_drift", "slow LED drift (0.8 % and 0.5 % over 700 s and 2300 s)", _lighting_drift),
    Effect("sensor_noise", "read (1.2 DN) and shot noise of the camera", _sensor_noise),
    Effect("glare", "specular highlights of the LED box mirrored in the curved nail plate", _glare),
    Effect("session_drift", "session-long vasoconstriction as the fingertip cools (1–4 % in green, "
           "τ 15–45 min)", _session_drift),
    Effect("placement", "re-placing the finger at every trajectory: contact point (1–1.5 mm), roll (3°), "
           "seat in the restraint (0.5 mm, 1.5°)", _placement),
    # with contact blanching the cross-axis response follows from the mechanics: no knob
    Effect("response_variability", "each drawn map pixel's response to the other two force directions "
           "(0.06 per N SD; drawn blanching only)", _response_variability, blanching=("drawn",)),
)}


def apply_effect(cfg: SessionConfig, effect: str, magnitude: float) -> SessionConfig:
    """``cfg`` with ``effect`` at ``magnitude`` × its nominal size (0 = off)."""
    if effect not in EFFECTS:
        raise ValueError(f"unknown effect {effect!r}; known: {sorted(EFFECTS)}")
    if not magnitude >= 0:
        raise ValueError(f"effect magnitude must be ≥ 0, got {magnitude!r}")
    if not EFFECTS[effect].applies(cfg):
        raise ValueError(f"effect {effect!r} has no meaning with simulation.blanching: "
                         f"{cfg.subject_params.blanching} (only with {' or '.join(EFFECTS[effect].blanching)})")
    return EFFECTS[effect].apply(cfg, float(magnitude))


def check_effects(effects: list[str], blanching: str) -> None:
    """Raise a ValueError naming every effect of ``effects`` that is unknown or has no meaning
    with the configured ``simulation.blanching``."""
    unknown = [e for e in effects if e not in EFFECTS]
    if unknown:
        raise ValueError(f"sensitivity.effects: unknown {unknown}; known: {sorted(EFFECTS)}")
    idle = [e for e in effects if not EFFECTS[e].applies_to(blanching)]
    if idle:
        raise ValueError(f"sensitivity.effects: {idle} have no meaning with simulation.blanching: {blanching} "
                         f"(remove them, or simulate with the blanching they need)")
