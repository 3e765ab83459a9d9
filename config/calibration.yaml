# Calibrating in less time, measured across people: eight subjects, both fingers, the white LED,
# on the default camera — 16 data sets, in their own data and results directories:
#   snakemake -j2 --configfile config/calibration.yaml calibration_efficiency
# Only what the comparisons need runs: simulation, ingest, the standard AAM, its registration and
# EigenNail, then rules/calibration.smk (which images to calibrate on, models that start from other
# people) and rules/adaptive.smk (every session recorded again by each adaptive design, each
# calibration scored on the same two later visits). `snakemake -j2 --configfile
# config/calibration.yaml` would run the whole study on these data sets as well. The default
# study's seed and camera (docs/analysis.md: calibrating in less time).
study:
  name: calibration
  seed: 20140801
  subjects: [S01, S02, S03, S04, S05, S06, S07, S08]
  fingers: [index, thumb]
  leds: [white]
data_source: simulate
data_dir: data/calibration
results_dir: results/calibration
simulation:
  grid: random
  grid_density: full
  camera:
    frame_width: 1024
    frame_height: 768
    aoi: auto
    framing_reach_mm: 6.0
    finger_scale: 1.0
    bits: 8
analysis:
  variants: [75_rgb]
  registration_methods: [oracle]
  variant_models: [eigennail]
  models: [eigennail]
  simulated_annotator: true
  smoothing:
    interpolation: smoothing_spline
    snap_radius_px: 3
  registration:
    max_search_pixels: null
    kernel_rounds: 0
    jump_shift_px: 5
    annotation_refinement_rounds: 1
    annotation_refinement_folds: 3
# the adaptive designs record half the grid, each block of 9 trajectories' targets chosen in the
# rest before it; the study's own sessions (the full grid) are the baseline
adaptive_sessions:
  designs: [random, spread, d_optimal, committee]
  fraction: 0.5
  block_trajectories: 9
monitoring:
  # two later sessions of every data set, the same for every design: the finger steady, and
  # placed anew before trajectory 14
  visits:
    steady: []
    replaced: [14]
  subjects: null
  model: eigennail
  intervals: placements
