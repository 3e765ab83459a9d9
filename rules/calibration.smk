# Which images to calibrate on: strategies that choose a data set's calibration images (random,
# a coarser grid, space filling in force, spread within each placement, D-optimal, a bootstrap
# committee), each scored by EigenNail's error on the same held-out images at equal image counts
# (fingernail/evaluation/calibration_design.py). `snakemake -j2 calibration_efficiency`; not part
# of `all`. It samples the standard registration's textures itself (they are temporary), so it
# never reruns the standard registration's evaluation.
#
# The same target compares models that start from other people (fingernail/evaluation/pooled.py):
# every data set of a finger registered into one generic frame, and for each subject a basis and
# head learnt from the other subjects' data sets of that finger and LED, adapted with a few of
# the subject's images, beside per-subject EigenNail on the same images; and a generic AAM of
# the other subjects' training images that pre-annotates the subject's own.


rule compare_calibration_strategies:
    input:
        session=get_session_json,
        images=get_session_images,
        registration=res(f"registration/{STANDARD_MODEL}.parquet"),
        frame_aam=res(f"aam/{STANDARD_MODEL}.npz"),
        forces=res("forces.parquet"),
        recording=res("log.parquet"),
    output:
        strategies=res("calibration/strategies.parquet"),
    params:
        seed=config["study"]["seed"],
        session=SID,
        settings=get_calibration_settings(),
    resources:
        mem_mb=by_attempt(2000),
        runtime=by_attempt(30),
    log:
        log_file("compare_calibration_strategies"),
    benchmark:
        benchmark_file("compare_calibration_strategies")
    script:
        "../scripts/compare_calibration_strategies.py"


rule build_generic_frame:
    input:
        aams=get_generic_frame_aams,
    output:
        frame=study("pooled/frame_{finger}.npz"),
    params:
        sessions=get_generic_frame_sessions,
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("build_generic_frame", what="{finger}"),
    benchmark:
        benchmark_file("build_generic_frame", what="{finger}")
    script:
        "../scripts/build_generic_frame.py"


rule sample_generic_textures:
    input:
        session=get_session_json,
        images=get_session_images,
        registration=res(f"registration/{STANDARD_MODEL}.parquet"),
        forces=res("forces.parquet"),
        frame=study("pooled/frame_{finger}.npz"),
    output:
        textures=temp(res("pooled/textures.npz")),
    params:
        session=SID,
    resources:
        mem_mb=by_attempt(1500),
        runtime=by_attempt(10),
    log:
        log_file("sample_generic_textures"),
    benchmark:
        benchmark_file("sample_generic_textures")
    script:
        "../scripts/sample_generic_textures.py"


rule compare_pooled_models:
    input:
        textures=get_pooled_textures,
    output:
        table=study("pooled/{finger}_{led}.parquet"),
    params:
        sessions=get_pooled_sessions,
        seed=config["study"]["seed"],
        settings=get_pooled_settings(),
    resources:
        mem_mb=by_attempt(4000),
        runtime=by_attempt(30),
    log:
        log_file("compare_pooled_models", what="{finger}_{led}"),
    benchmark:
        benchmark_file("compare_pooled_models", what="{finger}_{led}")
    script:
        "../scripts/compare_pooled_models.py"


rule preannotate_training:
    input:
        sessions=get_pooled_session_files,
        images=get_pooled_image_dirs,
        landmarks=get_pooled_landmarks,
        annotations=get_pooled_annotations,
    output:
        table=study("pooled/preannotation_{finger}_{led}.parquet"),
    params:
        sessions=get_pooled_sessions,
    resources:
        mem_mb=by_attempt(3000),
        runtime=by_attempt(30),
    log:
        log_file("preannotate_training", what="{finger}_{led}"),
    benchmark:
        benchmark_file("preannotate_training", what="{finger}_{led}")
    script:
        "../scripts/preannotate_training.py"


rule summarize_calibration:
    input:
        strategies=PLAN.for_sessions(res("calibration/strategies.parquet")),
        pooled=[study(f"pooled/{g}.parquet") for g in PLAN.pooled_groups()],
        preannotation=[study(f"pooled/preannotation_{g}.parquet") for g in PLAN.pooled_groups()],
    output:
        per_dataset=study("calibration/per_dataset.parquet"),
        efficiency=study("calibration/efficiency.parquet"),
        efficiency_csv=report(study("calibration/efficiency.csv"), caption="report/calibration_efficiency.rst",
                              category="Calibration", subcategory="Which images to calibrate on"),
        groups=study("calibration/groups.csv"),
        anova=report(study("calibration/anova.csv"), caption="report/calibration_efficiency.rst",
                     category="Calibration", subcategory="Which images to calibrate on"),
        tukey=report(study("calibration/tukey.csv"), caption="report/calibration_efficiency.rst",
                     category="Calibration", subcategory="Which images to calibrate on"),
        figure=report(study("figures/calibration_efficiency.png"), caption="report/calibration_efficiency.rst",
                      category="Calibration", subcategory="Which images to calibrate on"),
        # the pooled models need two subjects with a finger and LED in common
        **({"pooled": study("calibration/pooled.parquet"),
            "pooled_tests": report(study("calibration/pooled_tests.csv"), caption="report/pooled_models.rst",
                                   category="Calibration", subcategory="Models that start from other people"),
            "figure_pooled": report(study("figures/pooled_models.png"), caption="report/pooled_models.rst",
                                    category="Calibration", subcategory="Models that start from other people"),
            "preannotation": report(study("calibration/preannotation.csv"), caption="report/pooled_models.rst",
                                    category="Calibration", subcategory="Models that start from other people")}
           if PLAN.pooled_groups() else {}),
    params:
        sessions=[str(s) for s in PLAN.sessions],
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("summarize_calibration", what="study"),
    benchmark:
        benchmark_file("summarize_calibration", what="study")
    script:
        "../scripts/summarize_calibration.py"
