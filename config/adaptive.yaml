# Adaptive calibration sessions tested on later visits: each strategy of
# fingernail/acquisition/adaptive.py records the calibration sessions, every data set is
# calibrated on its session (the standard AAM and EigenNail), and the same person's later
# full-grid sessions (the default study's visits: the finger steady, or placed anew half way;
# the same visits for every strategy) are predicted by live prediction.
# scripts/bench/bench_adaptive.py runs one copy of this configuration per strategy (its own data
# and results directories and simulation.calibration_design) and compares them
# (docs/analysis.md: adaptive calibration sessions).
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
  # the default study's two later sessions of every data set: the finger steady, and placed anew
  # before trajectory 14 (the same visits for every strategy)
  visits:
    steady: []
    replaced: [14]
  subjects: null
  model: eigennail
  intervals: placements
