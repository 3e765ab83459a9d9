# Which images to calibrate on, measured across people: eight subjects, both fingers, the white
# LED, on the default camera — 16 data sets, in their own data and results directories:
#   snakemake -j2 --configfile config/calibration.yaml calibration_efficiency
# Only what the strategies need runs (simulation, ingest, the standard AAM and its registration,
# then rules/calibration.smk); `snakemake -j2 --configfile config/calibration.yaml` would run the
# whole study on these data sets as well. The default study's seed and camera
# (docs/analysis.md: which images to calibrate on).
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
