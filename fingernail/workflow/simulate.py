"""Rule function of ``rules/simulate.smk``: one session of the study on the simulated rig."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from fingernail.acquisition.session import SessionSummary
from fingernail.acquisition.sim.camera import CameraParams
from fingernail.acquisition.sim.pose import FingerMotionParams
from fingernail.acquisition.sim.session import SessionConfig, run_session

log = logging.getLogger("fingernail")


def session_config(subject: str, finger: str, led: str, study_seed: int,
                   simulation: Mapping[str, Any]) -> SessionConfig:
    """The session's :class:`SessionConfig` from the configuration's ``simulation`` mapping."""
    grid = simulation.get("grid", "random")
    return SessionConfig(subject=subject, finger=finger, led=led, study_seed=int(study_seed),
                         grid=None if grid == "random" else grid,
                         grid_density=simulation.get("grid_density", "full"),
                         camera=CameraParams.from_config(simulation.get("camera", {})),
                         finger_motion=FingerMotionParams(enabled=bool(simulation.get("finger_motion", True))))


def simulate_session(subject: str, finger: str, led: str, study_seed: int, simulation: Mapping[str, Any],
                     session_json: str, truth_parquet: str) -> SessionSummary:
    """Rule simulate_session: write ``data/raw/{subject}/{finger}_{led}/`` (whose ``session.json``
    is ``session_json``) and its truth (beside ``truth_parquet``), replacing what was there."""
    cfg = session_config(subject, finger, led, study_seed, simulation)
    raw_root = Path(session_json).parents[2]
    truth_root = Path(truth_parquet).parents[2]
    s = run_session(cfg, raw_root, truth_root, overwrite=True)
    log.info("%s: %d images, grid %s, region order %s, %d fault(s); simulated %.0f s (active %.0f s) "
             "in %.1f s wall (physics %.1f s, render+write %.1f s)", s.session.id, s.session.n_images,
             s.session.grid, s.session.region_order, len(s.session.faults), s.simulated_s, s.active_s,
             s.wall_s, s.wall_physics_s, s.wall_render_s)
    return s
