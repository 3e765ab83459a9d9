# Default study: 4 simulated subjects × {index, thumb} × {white, green}, full calibration
# grids, paper-scale finger (≈300×300 px) in a 512×384 camera AOI.
# Every key is documented in config/README.md and checked by config/schema/config.schema.yaml.
study:
  name: default
  seed: 20140801
  subjects: [S01, S02, S03, S04]
  fingers: [index, thumb]
  leds: [white, green]
data_source: simulate
data_dir: data
results_dir: results
simulation:
  grid: random
  grid_density: full
  camera:
    frame_width: 1024
    frame_height: 768
    aoi: [256, 192, 512, 384]
    finger_scale: 1.0
    bits: 8
analysis:
  variants: [75_rgb]
  # force models validated on each variant (fingernail.models.MODELS)
  models: [eigennail, lsm, shape_params, texture_params, appearance_params, pls, fixed_crop]
  simulated_annotator: true
  # beyond the dissertation (faithful: interpolation linear, snap_radius_px 0): follow
  # curves between sparse clicks and snap each landmark onto the clicked edge
  smoothing:
    interpolation: smoothing_spline
    snap_radius_px: 6
