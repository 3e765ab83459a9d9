# The 2-D-to-3-D registration of §3.2.1 against the other registrations: the default study's
# camera and subjects, every finger drawn with fiducial ink marks and recorded with a stereo
# pair (simulation.fiducial_marks; the ink hides the skin's colour under it, so these sessions
# are not the default study's), in their own data and results directories:
#   snakemake -j2 --configfile config/fiducial_marks.yaml
# The comparison of registration methods (docs/analysis.md) then includes marks_3d.
study:
  name: fiducial_marks
  seed: 20140801
  subjects: [S01, S02, S03, S04]
  fingers: [index, thumb]
  leds: [white, green]
data_source: simulate
data_dir: data/fiducial_marks
results_dir: results/fiducial_marks
simulation:
  grid: random
  grid_density: full
  fiducial_marks: true
  camera:
    frame_width: 1024
    frame_height: 768
    aoi: auto
    framing_reach_mm: 6.0
    finger_scale: 1.0
    bits: 8
analysis:
  variants: [75_rgb]
  registration_methods: [rigid, hand_to_finger, marks_3d, oracle]
  variant_models: [eigennail]
  models: [eigennail]
  simulated_annotator: true
  # the default study's registration settings (config/config.yaml gives the reasons)
  smoothing:
    interpolation: smoothing_spline
    snap_radius_px: 3
  registration:
    max_search_pixels: null
    kernel_rounds: 0
    jump_shift_px: 5
    annotation_refinement_rounds: 1
    annotation_refinement_folds: 3
  marks_3d:
    # the method's 3-D pose; `similarity` takes the same marks flat (docs/analysis.md)
    pose: weak_perspective
# no later visits (the default study plays them; here they would only repeat it): of the
# visited subjects' data sets, none
monitoring:
  datasets: []
