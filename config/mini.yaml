# CI study: small and fast, but with two subjects, both fingers and both LEDs so that every
# comparison of the statistics downstream has groups and blocks (two subjects suffice: a
# comparison is blocked by data set or by subject, fingernail.study.stats.choose_block).
study:
  name: mini
  seed: 7
  subjects: [S01, S02]
  fingers: [index, thumb]
  leds: [white, green]
data_source: simulate
data_dir: data
results_dir: results
simulation:
  grid: random
  grid_density: coarse
  camera:
    frame_width: 352
    frame_height: 288
    aoi: auto
    finger_scale: 0.4
    bits: 8
analysis:
  # registration variants (§3.6), each with its own AAM; 75_rgb is the standard model. CI runs
  # two through the workflow (every variant and method runs through its stage functions in
  # tests/test_workflow_e2e.py); the default config runs all
  variants: [75_rgb, sides_rgb]
  # registrations without an AAM of their own: prior methods (§3.2.1), Convert Sides (§3.7),
  # the ground-truth oracle (simulated sessions only)
  registration_methods: [rigid, convert_sides, oracle]
  # models validated on every registration but the standard (which gets all of `models`)
  variant_models: [eigennail]
  # force models validated on each variant (fingernail.models.MODELS)
  models: [eigennail, eigennail_cv, lsm, shape_params, texture_params, appearance_params, pls, fixed_crop]
  # the per-data-set figures (AAM and registration diagnostics, contribution maps) for two data
  # sets covering both fingers and LEDs: they are ≈ 15 % of the mini study's job time
  figures_for: [S01/index_white, S02/thumb_green]
  simulated_annotator: true
  # each registration setting chosen by the kernel registration error and EigenNail's
  # validation error together, not by truth (docs/registration.md). Beyond the dissertation
  # (faithful: interpolation linear, snap_radius_px 0): follow curves between sparse clicks
  # and snap each landmark onto the clicked edge within 3 px
  smoothing:
    interpolation: smoothing_spline
    snap_radius_px: 3
  registration:
    # every reference pixel searched, as the dissertation does (§3.4.6): the lattice
    # (max_search_pixels 6000) is faster but no better by either measure
    max_search_pixels: null
    # beyond §3.4.6, rounds of training images added where the kernel error is highest: the
    # lab's measures favour one round (docs/registration.md), but with a person clicking, each
    # rerun can pick new worst images and ask again (a recorded session still asked after four
    # reruns), so it stays off, the dissertation's, until a round's picks are kept across reruns
    kernel_rounds: 0
    # beyond §3.4.6, whose person re-placed the pose by hand after a jump: a search whose
    # residual rose restarts from the automatic initialisation only if the image itself moved
    # this far, or turned or scaled, since the last good fit (phase correlation); a large force
    # change raises the residual too, and then the initialisation found the same place again
    # (10 of 157 initialisations on a default data set with it, the landmarks unchanged, the
    # registration 6–19 % faster; docs/performance.md)
    jump_shift_px: 5
    # beyond §3.4, the training clicks refined before each model is built: every training
    # image fitted by the model of the others, its landmarks moved half way to that fit. The
    # lab's rule chooses 3 rounds; one round is better than none by both lab measures on every
    # seed checked, and beyond it EigenNail improves on the choice run only while the kernel
    # error, which favours the refinement by construction, improves everywhere; one round costs
    # 1.6–2× the registration time where 3 cost 3× (docs/registration.md)
    annotation_refinement_rounds: 1
    # the other images' model per fold of three, not per image (leave one out): the lab's
    # measures together choose 3 folds on the choice run (kernel error lower on 5 of 8 data
    # sets, EigenNail on 4), at 40 % less registration time; truth's landmark error prefers
    # leave one out on every seed, by 0.01–0.13 px (docs/registration.md)
    annotation_refinement_folds: 3
  # per-image prediction and registration times of 30 images, not 100: a CI study needs the
  # measurement, not its precision (each timed registration is an AAM search)
  timing:
    n_images: 30
  # `calibration_efficiency` (not part of `all`; tests/test_workflow_e2e.py runs it on the mini
  # study): three test/pool repeats and a committee of four, not ten and eight; the pooled models
  # on two repeats and 80 basis images per data set, not five and 200
  calibration:
    n_repeats: 3
    committee_size: 4
  pooled:
    n_repeats: 2
    basis_images: 80
# later sessions of the calibrated data sets (beyond the dissertation): each played through
# live prediction with its intervals and the re-placement monitor; simulated here as the same
# person another day, the finger steady, or lifted and placed anew before trajectory 14
monitoring:
  visits:
    steady: []
    replaced: [14]
  # two data sets, both fingers and LEDs: the visits' own tests play theirs through the stage
  # functions (tests/test_workflow_e2e.py); here they feed the study's visits table and figure
  datasets: [S01/index_white, S01/thumb_green]
