# The dissertation's scale: 16 subjects, full 1024×768 frames, paper-scale finger.
study:
  name: paper
  seed: 20140801
  subjects: [S01, S02, S03, S04, S05, S06, S07, S08, S09, S10, S11, S12, S13, S14, S15, S16]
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
    aoi: [0, 0, 1024, 768]
    finger_scale: 1.0
    bits: 8
analysis:
  variants: [75_rgb]
  # force models validated on each variant (fingernail.models.MODELS)
  models: [eigennail, fixed_crop]
  simulated_annotator: true
  # beyond the dissertation (faithful: interpolation linear, snap_radius_px 0): follow
  # curves between sparse clicks and snap each landmark onto the clicked edge
  smoothing:
    interpolation: smoothing_spline
    snap_radius_px: 6
