# Adaptive calibration sessions tested on a later visit: each strategy of
# fingernail/acquisition/adaptive.py records its calibration sessions, every data set is calibrated
# on them (the standard AAM and EigenNail), and the same person's later full-grid session (the
# same visit for every strategy: the finger placed anew before every trajectory, as in a
# calibration) is predicted by live prediction. scripts/bench/bench_adaptive.py runs one copy of
# this configuration per strategy (its own data and results directories, its
# simulation.calibration_design) and compares them (docs/analysis.md: adaptive sessions).
study:
  name: adaptive
  seed: 20140801
  subjects: [S01, S02, S03, S04, S05, S06, S07, S08]
  fingers: [index, thumb]
  leds: [white]
data_source: simulate
data_dir: data/adaptive
results_dir: results/adaptive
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
  calibration_design:
    strategy: full
    fraction: 1.0
    block_trajectories: 9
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
monitoring:
  visits:
    steady: null     # the default configuration's visits are not played
    replaced: null
    later: [2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27]
  subjects: null
  model: eigennail
  intervals: placements
