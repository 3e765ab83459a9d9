# CI study: small and fast, but with ≥3 subjects, both fingers and both LEDs so that the
# statistics downstream have groups.
study:
  name: mini
  seed: 7
  subjects: [S01, S02, S03]
  fingers: [index, thumb]
  leds: [white, green]
data_source: simulate
data_dir: data
results_dir: results
simulation:
  grid: random
  grid_density: coarse
  camera:
    frame_width: 320
    frame_height: 240
    aoi: [0, 0, 320, 240]
    finger_scale: 0.4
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
