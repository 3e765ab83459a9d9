$schema: "https://json-schema.org/draft/2020-12/schema"
title: fingernail workflow configuration
description: Documented key by key in config/README.md. Unknown keys are rejected.
type: object
additionalProperties: false
required: [study, data_source]
properties:
  study:
    type: object
    additionalProperties: false
    required: [subjects, fingers, leds, seed]
    properties:
      name:
        type: string
        default: study
      seed:
        type: integer
        minimum: 0
        description: study seed; every session's seed derives from it and the session id
      subjects:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          type: string
          pattern: "^S[0-9]{2,3}$"
      fingers:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          enum: [index, thumb]
      leds:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          enum: [white, green]
  data_source:
    enum: [simulate, recorded]
    description: simulate = the workflow generates data/raw with the simulated rig; recorded = data/raw is given
  data_dir:
    type: string
    default: data
  results_dir:
    type: string
    default: results
  log_tag:
    type: string
    default: ""
    pattern: "^([a-z0-9_]+(\\.[0-9]+)?/)*$"
    description: put between a log's (and benchmark's) rule and its name, logs/<rule>/<tag>…; a copy of the study for an adaptive design writes designs/<design>_<share %>/ (set by rules/adaptive.smk)
  adaptive_sessions:
    type: object
    additionalProperties: false
    default: {}
    description: the `calibration_efficiency` target records every data set's calibration session again with each design (simulated studies only; the study's own full-grid sessions are the baseline) and scores each on the study's later visits (monitoring.visits)
    properties:
      designs:
        type: array
        uniqueItems: true
        items: {enum: [random, spread, d_optimal, committee]}
        default: []
      fraction:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.5
        description: share of each trajectory's grid points an adaptive session records
      block_trajectories:
        enum: [1, 3, 9, 27]
        default: 9
        description: trajectories per block; the design chooses the next block's targets in the rest before it (committee needs fewer than 27)
  rig_comparison:
    type: object
    additionalProperties: false
    default: {}
    description: the `compare_rigs` target (simulated studies only; not part of `all`) — each data set on the maglev rig and on a fixed force sensor, same simulated people
    properties:
      datasets:
        type: array
        minItems: 2
        uniqueItems: true
        items: {type: string, pattern: "^S[0-9]{2,3}/(index|thumb)_(white|green)$"}
        description: data sets compared (default the study's first four subjects' first finger and LED)
      n_splits: {type: integer, minimum: 2, default: 100}
  monitoring:
    type: object
    description: later sessions (visits) of calibrated data sets through live prediction, with intervals and the re-placement monitor
    additionalProperties: false
    default: {}
    properties:
      # visit name → the trajectories before which the finger is placed anew in a simulated
      # visit ([]: never; [14]: once, half way); a lab records its visits into data/visits/<name>/raw/
      visits:
        type: object
        default: {}
        additionalProperties: {type: array, items: {type: integer, minimum: 2, maximum: 27}}
      subjects: {type: [array, "null"], items: {type: string}, default: null}
      # of those subjects' data sets, only these (null: all of them)
      datasets:
        type: [array, "null"]
        items: {type: string, pattern: "^S[0-9]{2,3}/(index|thumb)_(white|green)$"}
        uniqueItems: true
        default: null
      model: {type: string, default: eigennail}
      intervals: {enum: [placements, images], default: placements}
      visits_data_dir:
        type: [string, "null"]
        default: null
        description: where the visits' sessions are ({dir}/visits/<visit>/raw/); null = data_dir. A copy of the study for an adaptive design predicts the study's visits (set by rules/adaptive.smk)
  sensitivity:
    type: object
    additionalProperties: false
    default: {}
    description: the `sensitivity` target (simulated studies only); not part of `all`
    properties:
      effects:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          enum: [cardiac_pulse, vasomotion, slow_pooling, finger_motion, lighting_drift, sensor_noise, glare,
                 placement, session_drift, response_variability]
        # response_variability: drawn blanching only (checked in rules/common.smk)
        default: [cardiac_pulse, vasomotion, slow_pooling, finger_motion, lighting_drift, sensor_noise, glare,
                  placement, session_drift]
      magnitudes:
        type: array
        minItems: 2
        uniqueItems: true
        items: {type: number, minimum: 0}
        default: [0, 0.5, 1, 2]
      datasets:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string, pattern: "^S[0-9]{2,3}/(index|thumb)_(white|green)$"}
        description: data sets simulated for every point (default the study's first two subjects' first finger and LED)
      n_splits: {type: integer, minimum: 2, default: 100}
  simulation:
    type: object
    additionalProperties: false
    default: {}
    properties:
      grid:
        enum: [random, cartesian, cylindrical]
        default: random
      grid_density:
        enum: [full, coarse]
        default: full
      finger_motion:
        type: boolean
        default: true
      colour:
        enum: [fixed, spectral]
        default: spectral
      placement:
        type: boolean
        default: true
      fiducial_marks:
        type: boolean
        default: false
        description: ink marks drawn on the finger and a stereo pair per session, for the 2-D-to-3-D registration (registration method marks_3d)
      blanching:
        enum: [drawn, contact]
        default: contact
      session_drift:
        type: boolean
        default: true
      calibration_design:
        type: object
        additionalProperties: false
        default: {}
        description: full = every grid point (§4.3.3); random, spread, d_optimal or committee = an adaptive session recording a share of each trajectory's region points, each block's targets chosen from what it has recorded so far (committee = the disagreement of a bootstrap committee of EigenNails refitted on the recorded images; visits always record the full grid)
        properties:
          strategy:
            enum: [full, random, spread, d_optimal, committee]
            default: full
          fraction:
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 1.0
          block_trajectories:
            enum: [1, 3, 9, 27]
            default: 9
      rig:
        type: object
        additionalProperties: false
        default: {}
        properties:
          kind:
            enum: [maglev, fixed_sensor]
            default: maglev
            description: maglev = the flotor under force control (chapter 2); fixed_sensor = the subject presses to targets on a fixed force sensor (§2.2.2); compensation and gains are the maglev's
          compensation:
            enum: [nominal, identified]
            default: nominal
          gains:
            enum: [table_2_2, tuned]
            default: table_2_2
          finger_impedance:
            description: the finger behind the pad as a mass-spring-damper to where the subject holds it (axes x lateral, y distal, z normal); absent or null = the pad anchored kinematically (§2.4.4's model)
            oneOf:
              - type: "null"
              - type: object
                additionalProperties: false
                properties:
                  mass_kg:
                    type: number
                    exclusiveMinimum: 0
                    default: 0.006
                  stiffness_N_per_m:
                    type: array
                    items: {type: number, exclusiveMinimum: 0}
                    minItems: 3
                    maxItems: 3
                    default: [300.0, 1200.0, 300.0]
                  damping_Ns_per_m:
                    type: array
                    items: {type: number, minimum: 0}
                    minItems: 3
                    maxItems: 3
                    default: [3.0, 12.0, 3.0]
          identification:
            type: object
            additionalProperties: false
            default: {}
            properties:
              kinematic_poses:
                type: integer
                minimum: 10
                default: 120
              inertial_duration_s:
                type: number
                minimum: 5
                default: 80.0
              tuning_evaluations:
                type: integer
                minimum: 1
                default: 300
              tracking_subjects:
                type: array
                items:
                  type: string
                  pattern: "^S[0-9]{2}$"
                minItems: 1
                default: [S01, S02, S03, S04]
      camera:
        type: object
        additionalProperties: false
        default: {}
        properties:
          frame_width:
            type: integer
            minimum: 64
            default: 1024
          frame_height:
            type: integer
            minimum: 48
            default: 768
          aoi:
            oneOf:
              - type: array
                items:
                  type: integer
                  minimum: 0
                minItems: 4
                maxItems: 4
              - const: auto
            default: [0, 0, 1024, 768]
          framing_reach_mm:
            type: number
            minimum: 0
            default: 6.0
          finger_scale:
            type: number
            exclusiveMinimum: 0
            maximum: 2
            default: 1.0
          bits:
            enum: [8, 16]
            default: 8
          glare:
            type: boolean
            default: true
  analysis:
    type: object
    additionalProperties: false
    default: {}
    properties:
      variants:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          type: string
          pattern: "^(75|50|25|15|6|sides)_(rgb|gray|red|green|blue)$"
        default: [75_rgb, 50_rgb, 25_rgb, 15_rgb, 6_rgb, 75_gray, 75_red, 75_green, 75_blue, sides_rgb]
      registration_methods:
        type: array
        uniqueItems: true
        items:
          enum: [rigid, harris, canny, hand_to_finger, marks_3d, convert_sides, oracle]
        default: [rigid, harris, canny, hand_to_finger, convert_sides, oracle]
      variant_models:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          enum: [eigennail, eigennail_cv, lsm, shape_params, texture_params, appearance_params, pls, fixed_crop]
        default: [eigennail]
      conversion_interpolation:
        enum: [linear, spline, smoothing_spline]
        default: linear
      tracking:
        description: rig tracking RMS (§2.5.2) leaves out these windows around faults and restarts
        type: object
        additionalProperties: false
        default: {}
        properties:
          pre_fault_s: {type: number, minimum: 0, default: 0.5}
          settle_s: {type: number, minimum: 0, default: 0.5}
      marks_3d:
        type: object
        additionalProperties: false
        default: {}
        description: the 2-D-to-3-D registration (registration method marks_3d)
        properties:
          # weak_perspective: the finger's 3-D pose through its marks (the method's); similarity:
          # the same marks taken flat (the other prior methods' assumption)
          pose: {enum: [weak_perspective, similarity], default: weak_perspective}
      prior_methods:
        type: object
        additionalProperties: false
        default: {}
        properties:
          blur_sigma_px: {type: number, minimum: 0, default: 1.5}
          opening_px: {type: integer, minimum: 0, default: 5}
          max_features: {type: integer, minimum: 3, default: 400}
          harris_quality: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.001}
          harris_min_distance_px: {type: number, minimum: 0, default: 4.0}
          harris_k: {type: number, exclusiveMinimum: 0, default: 0.04}
          canny_low: {type: number, exclusiveMinimum: 0, default: 10.0}
          canny_high: {type: number, exclusiveMinimum: 0, default: 30.0}
          patch_radius_px: {type: integer, minimum: 1, default: 7}
          min_correlation: {type: number, minimum: -1, maximum: 1, default: 0.8}
          ransac_threshold_px: {type: number, exclusiveMinimum: 0, default: 2.0}
          ransac_iterations: {type: integer, minimum: 1, default: 2000}
          ransac_confidence: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.995}
          min_inliers: {type: integer, minimum: 2, default: 8}
          hft_max_angle_deg: {type: number, exclusiveMinimum: 0, maximum: 90, default: 8.0}
          hft_window_px: {type: integer, minimum: 1, default: 7}
          hft_min_fraction: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.6}
          hft_radius_widths: {type: number, exclusiveMinimum: 0, default: 0.75}
          hft_max_scale: {type: number, minimum: 1, default: 1.3}
          # Harris and Canny: blur, RANSAC threshold and match correlation chosen per data set
          # (registered share, then inliers; no truth), as the dissertation tuned them per data set
          tune: {type: boolean, default: true}
      models:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          enum: [eigennail, eigennail_cv, lsm, shape_params, texture_params, appearance_params, pls, fixed_crop]
        default: [eigennail, eigennail_cv, lsm, shape_params, texture_params, appearance_params, pls, fixed_crop]
      figures_for:
        # the data sets that get the per-data-set figures (AAM and registration diagnostics,
        # contribution maps); null: every data set
        type: [array, "null"]
        items: {type: string, pattern: "^S[0-9]{2,3}/(index|thumb)_(white|green)$"}
        uniqueItems: true
        default: null
      simulated_annotator:
        type: boolean
        default: true
      decode_once:
        type: boolean
        default: true
      smoothing:
        type: object
        additionalProperties: false
        default: {}
        properties:
          interpolation:
            enum: [linear, spline, smoothing_spline]
            default: linear
          snap_radius_px:
            type: number
            minimum: 0
            default: 0
      training:
        type: object
        additionalProperties: false
        default: {}
        properties:
          core_shear_N:
            type: number
            exclusiveMinimum: 0
            default: 0.5
      registration:
        type: object
        additionalProperties: false
        default: {}
        properties:
          max_passes:
            type: integer
            minimum: 1
            default: 3
          jump_factor:
            type: number
            minimum: 1
            default: 1.5
          jump_shift_px:
            type: [number, "null"]
            minimum: 0
            default: null
            description: a search whose residual rose counts as a jump only if the image moved since the image of the last good fit (shifted at least this many pixels, or not by a pure shift; phase correlation); null = every such search does
          frame_tolerance_px:
            type: number
            minimum: 0
            default: 1.0
          group_method:
            enum: [all, force, runs]
            default: all
          max_search_pixels:
            type: [integer, "null"]
            minimum: 1
            default: 6000
          kernel_rounds:
            description: rounds of training images added where the kernel registration error is highest (0 = §3.4.6 as written)
            type: integer
            minimum: 0
            default: 0
          kernel_images:
            description: training images added per kernel round
            type: integer
            minimum: 1
            default: 6
          annotation_refinement_rounds:
            description: groupwise refinement rounds of the training landmarks before each model is built, each image fitted by the model of the others (0 = the clicks as they are, §3.4)
            type: integer
            minimum: 0
            default: 0
          annotation_refinement_weight:
            description: how far each refinement round moves a training image's landmarks towards its leave-one-out fit
            type: number
            minimum: 0
            maximum: 1
            default: 0.5
          annotation_refinement_folds:
            description: models per refinement round (the training images dealt into this many folds, each fitted by the model of the others); null = leave one out, a model per training image
            type: [integer, "null"]
            minimum: 2
            default: null
      registration_error:
        type: object
        additionalProperties: false
        default: {}
        properties:
          kernel_width_N:
            type: number
            exclusiveMinimum: 0
            default: 0.25
          cutoff_N:
            type: number
            exclusiveMinimum: 0
            default: 0.5
      validation:
        type: object
        additionalProperties: false
        default: {}
        properties:
          n_splits:
            type: integer
            minimum: 1
            default: 100
          validation_fraction:
            type: number
            exclusiveMinimum: 0
            exclusiveMaximum: 1
            default: 0.25
          variance_kept:
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 0.99
      intervals:
        # conformal 95 % intervals on every prediction (fingernail.evaluation.intervals)
        type: object
        additionalProperties: false
        default: {}
        properties:
          alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.05}
          # σ = (texture residual / its median)^power; 0: the same scale for every image
          difficulty_power: {type: number, minimum: 0, default: 0.0}
          # Mondrian bins of the predicted Fz (fewer for data sets under 50 images a bin)
          mondrian_bins: {type: integer, minimum: 1, default: 3}
          # folds of whole trajectories for the intervals of placements the model has not seen
          placement_folds: {type: integer, minimum: 2, default: 9}
      lsm:
        type: object
        additionalProperties: false
        default: {}
        properties:
          kernel_width_N: {type: number, exclusiveMinimum: 0, default: 1.0}
          neighbour_widths: {type: number, exclusiveMinimum: 0, default: 3.0}
          # 0: no minimum-neighbour guard (the author's later code); singular local fits still have none
          min_neighbours: {type: integer, minimum: 0, default: 5}
          gradient_fraction: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.2}
          min_range: {type: number, minimum: 0, default: 5.0}
          min_correlation: {type: number, minimum: 0, maximum: 1, default: 0.8}
          weights: {enum: [intensity, residual], default: intensity}
          local_weighting: {enum: [kernel, squared], default: kernel}
          clamp: {type: boolean, default: true}
          min_in_range: {type: number, minimum: 0, maximum: 1, default: 0.5}
      eigennail_cv:
        type: object
        additionalProperties: false
        default: {}
        properties:
          max_components: {type: integer, minimum: 1, default: 400}
          inner_folds: {type: integer, minimum: 2, default: 5}
      pls:
        type: object
        additionalProperties: false
        default: {}
        properties:
          max_components: {type: integer, minimum: 1, default: 30}
          inner_folds: {type: integer, minimum: 2, default: 5}
      reduction:
        type: object
        additionalProperties: false
        default: {}
        properties:
          removed_fractions:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
            default: [0.16666666666666666, 0.3333333333333333, 0.5, 0.6666666666666666]
      observability:
        type: object
        additionalProperties: false
        default: {}
        properties:
          matrix: {enum: [eigennail_design, force_design, force_design_scaled], default: eigennail_design}
      calibration:
        # `snakemake calibration_efficiency`: which images to calibrate on (fingernail/evaluation/calibration_design.py)
        type: object
        additionalProperties: false
        default: {}
        properties:
          strategies:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [random, coarse_grid, space_filling, spread_per_placement, d_optimal, committee,
                           committee_per_placement]}
            default: [random, coarse_grid, space_filling, spread_per_placement, d_optimal, committee,
                      committee_per_placement]
          budgets:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
            default: [0.1, 0.2, 0.3, 0.4, 0.5, 0.75]
          n_repeats: {type: integer, minimum: 1, default: 10}
          test_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.25}
          start_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.05}
          block_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.05}
          committee_size: {type: integer, minimum: 2, default: 8}
          diversity_N: {type: number, exclusiveMinimum: 0, default: 0.25}
      pooled:
        # `snakemake calibration_efficiency`: models that start from other people (fingernail/evaluation/pooled.py)
        type: object
        additionalProperties: false
        default: {}
        properties:
          counts:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: integer, minimum: 0}
            default: [0, 10, 25, 50, 100, 200]
          n_repeats: {type: integer, minimum: 1, default: 5}
          test_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.25}
          basis_images: {type: integer, minimum: 3, default: 200}
          ridge_grid:
            type: array
            minItems: 1
            items: {type: number, exclusiveMinimum: 0}
            default: [0.001, 0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]
      timing:
        type: object
        additionalProperties: false
        default: {}
        properties:
          n_images: {type: integer, minimum: 1, default: 100}
          registration: {type: boolean, default: true}
