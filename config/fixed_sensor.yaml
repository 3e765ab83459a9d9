# A study recorded on a fixed force sensor instead of the maglev rig: the simulated subject
# presses to each target shown on the display (simulation.rig.kind, §2.2.2), as labs without a
# magnetic-levitation rig calibrate. Four subjects at the mini study's scale, in their own data
# and results directories so that the default study's stay untouched:
#   snakemake -j2 --configfile config/fixed_sensor.yaml
# The workflow is the same; only the sessions' rig differs (docs/rig.md: the fixed force sensor).
study:
  name: fixed_sensor
  seed: 7
  subjects: [S01, S02, S03, S04]
  fingers: [index, thumb]
  leds: [white, green]
data_source: simulate
data_dir: data/fixed_sensor
results_dir: results/fixed_sensor
simulation:
  grid: random
  grid_density: coarse
  rig:
    kind: fixed_sensor
  camera:
    frame_width: 352
    frame_height: 288
    aoi: auto
    finger_scale: 0.4
    bits: 8
analysis:
  variants: [75_rgb]
  registration_methods: [rigid, oracle]
  variant_models: [eigennail]
  models: [eigennail, eigennail_cv, lsm, shape_params, texture_params, appearance_params, pls, fixed_crop]
  simulated_annotator: true
  smoothing:
    interpolation: smoothing_spline
    snap_radius_px: 3
  registration:
    max_search_pixels: null
    kernel_rounds: 0
