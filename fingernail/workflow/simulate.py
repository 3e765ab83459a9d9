"""Rule function of ``rules/simulate.smk``: one session of the study on the simulated rig."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from fingernail.acquisition.adaptive import DesignParams
from fingernail.acquisition.session import SessionSummary
from fingernail.acquisition.sim.camera import CameraParams
from fingernail.acquisition.sim.ink import InkParams
from fingernail.acquisition.sim.pose import FingerMotionParams
from fingernail.acquisition.sim.session import SessionConfig, run_session
from fingernail.acquisition.sim.placement import PlacementParams
from fingernail.acquisition.sim.subject import SubjectParams

log = logging.getLogger("fingernail")


def rig_params(simulation: Mapping[str, Any], identification: str | None = None):
    """The rig's settings from ``simulation.rig`` (and ``rig.json`` when it asks for the
    identified compensator or the tuned gains)."""
    from fingernail.acquisition.identify.rig import load_identification, rig_params_for

    rig = simulation.get("rig", {}) or {}
    ident = load_identification(identification) if identification else None
    return rig_params_for(rig.get("compensation", "nominal"), rig.get("gains", "table_2_2"), ident)


# keys missing from ``simulation`` keep the simulator's own defaults (the schema's are the same)
SUBJECT = SubjectParams()
_COLOUR = {True: "spectral", False: "fixed"}


def session_config(subject: str, finger: str, led: str, study_seed: int,
                   simulation: Mapping[str, Any], identification: str | None = None) -> SessionConfig:
    """The session's :class:`SessionConfig` from the configuration's ``simulation`` mapping."""
    grid = simulation.get("grid", "random")
    return SessionConfig(subject=subject, finger=finger, led=led, study_seed=int(study_seed),
                         rig=rig_params(simulation, identification),
                         grid=None if grid == "random" else grid,
                         grid_density=simulation.get("grid_density", "full"),
                         camera=CameraParams.from_config(simulation.get("camera", {})),
                         finger_motion=FingerMotionParams(enabled=bool(simulation.get("finger_motion", True))),
                         subject_params=SubjectParams(
                             spectral_colour=simulation.get("colour", _COLOUR[SUBJECT.spectral_colour]) == "spectral",
                             session_drift=bool(simulation.get("session_drift", SUBJECT.session_drift)),
                             blanching=simulation.get("blanching", SUBJECT.blanching)),
                         placement=PlacementParams(enabled=bool(simulation.get("placement", PlacementParams().enabled))),
                         rig_kind=(simulation.get("rig", {}) or {}).get("kind", "maglev"),
                         finger_impedance=finger_impedance((simulation.get("rig", {}) or {}).get("finger_impedance")),
                         ink=InkParams(enabled=bool(simulation.get("fiducial_marks", False))),
                         design=DesignParams.from_config(simulation.get("calibration_design")))


def finger_impedance(spec: Mapping[str, Any] | None):
    """``simulation.rig.finger_impedance`` as a :class:`~fingernail.acquisition.sim.contact.FingerImpedance`
    (None or absent: the kinematic anchor of §2.4.4's model); missing keys keep its defaults."""
    from fingernail.acquisition.sim.contact import FingerImpedance

    if spec is None:
        return None
    return FingerImpedance(**{k: tuple(float(x) for x in v) if isinstance(v, (list, tuple)) else float(v)
                              for k, v in spec.items()})


def simulate_session(subject: str, finger: str, led: str, study_seed: int, simulation: Mapping[str, Any],
                     session_json: str, truth_parquet: str, identification: str | None = None) -> SessionSummary:
    """Rule simulate_session: write ``data/raw/{subject}/{finger}_{led}/`` (whose ``session.json``
    is ``session_json``) and its truth (beside ``truth_parquet``), replacing what was there.
    ``identification``: the study's ``rig.json`` (needed for ``simulation.rig`` other than nominal/table_2_2)."""
    cfg = session_config(subject, finger, led, study_seed, simulation, identification)
    raw_root = Path(session_json).parents[2]
    truth_root = Path(truth_parquet).parents[2]
    s = run_session(cfg, raw_root, truth_root, overwrite=True)
    log.info("%s: %d images, grid %s, region order %s, %d fault(s); simulated %.0f s (active %.0f s) "
             "in %.1f s wall (physics %.1f s, render+write %.1f s)", s.session.id, s.session.n_images,
             s.session.grid, s.session.region_order, len(s.session.faults), s.simulated_s, s.active_s,
             s.wall_s, s.wall_physics_s, s.wall_render_s)
    return s


def simulate_visit(subject: str, finger: str, led: str, study_seed: int, simulation: Mapping[str, Any],
                   visit: str, raw_root: str | Path, truth_root: str | Path, *, grid: str | None = None,
                   replace_at: tuple[int, ...] | None = None, identification: str | None = None,
                   overwrite: bool = False) -> SessionSummary:
    """Another session of a simulated data set: the same person's finger under the same LED on
    the same rig, on another ``visit`` (:attr:`~fingernail.acquisition.sim.session.SessionConfig.seed_key`),
    written under ``raw_root``/``truth_root`` (``{subject}/{finger}_{led}/``).

    ``grid`` fixes the calibration grid (the first visit's, so that the forces span the same
    range); ``replace_at`` says before which trajectories the finger is lifted and placed anew
    (None: before every one, as in a calibration; ``(14,)``: once, half way; ``()``: never).
    A visit records the full grid even when the calibration was adaptive
    (``simulation.calibration_design``): it is the later use the calibration is tested on.
    """
    cfg = session_config(subject, finger, led, study_seed, simulation, identification)
    placement = replace(cfg.placement, replace_at=None if replace_at is None else tuple(int(k) for k in replace_at))
    cfg = replace(cfg, visit=visit, grid=grid if grid is not None else cfg.grid, placement=placement,
                  design=DesignParams())
    return run_session(cfg, raw_root, truth_root, overwrite=overwrite)


def identify_rig(rig_json: str, study_seed: int, identification: Mapping[str, Any] | None = None):
    """Rule identify_rig: identify the study's simulated rig and tune its gains; everything into
    ``rig_json``'s directory (``results/rig/``), the compensator and gains into ``rig_json``."""
    from fingernail.acquisition.identify.rig import IdentificationSettings
    from fingernail.acquisition.identify.rig import identify_rig as run

    return run(Path(rig_json).parent, int(study_seed), IdentificationSettings.from_config(dict(identification or {})))
