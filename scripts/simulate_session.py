"""Snakemake script of rule simulate_session: one session on the simulated rig."""

from fingernail.acquisition.session import SessionConfig, run_session
from fingernail.acquisition.sim import CameraParams
from fingernail.acquisition.sim.pose import FingerMotionParams
from fingernail.workflow import rule_logging

sm = snakemake  # noqa: F821 (injected by Snakemake)
with rule_logging(sm.log[0]) as log:
    sim = dict(sm.params.simulation)
    cam = dict(sim.get("camera", {}))
    camera = CameraParams(frame_width=int(cam.get("frame_width", 1024)), frame_height=int(cam.get("frame_height", 768)),
                          aoi=tuple(int(v) for v in cam.get("aoi", (0, 0, 1024, 768))),
                          finger_scale=float(cam.get("finger_scale", 1.0)), bits=int(cam.get("bits", 8)))
    grid = sim.get("grid", "random")
    cfg = SessionConfig(subject=sm.wildcards.subject, finger=sm.wildcards.finger, led=sm.wildcards.led,
                        study_seed=int(sm.params.seed), grid=None if grid == "random" else grid,
                        grid_density=sim.get("grid_density", "full"), camera=camera,
                        finger_motion=FingerMotionParams(enabled=bool(sim.get("finger_motion", True))))
    s = run_session(cfg, sm.params.raw_root, sm.params.truth_root, overwrite=True)
    log.info("%s: %d images, grid %s, region order %s, %d fault(s); simulated %.0f s (active %.0f s) "
             "in %.1f s wall (physics %.1f s, render+write %.1f s)", s.session.id, s.session.n_images,
             s.session.grid, s.session.region_order, len(s.session.faults), s.simulated_s, s.active_s,
             s.wall_s, s.wall_physics_s, s.wall_render_s)
