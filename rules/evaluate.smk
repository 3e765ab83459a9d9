# Evaluation per data set: registration error, and every configured force model validated
# over repeated random splits on every configured registration.


rule compute_registration_error:
    input:
        unpack(get_regerror_inputs),
    output:
        regerror=res("regerror/{registration}.parquet"),
    params:
        truth_dir=get_truth_dir,
        kernel=config["analysis"]["registration_error"],
        interpolation=config["analysis"]["conversion_interpolation"],
    resources:
        mem_mb=by_attempt(2500),
        runtime=by_attempt(15),
    log:
        log_file("compute_registration_error", "_{registration}"),
    benchmark:
        benchmark_file("compute_registration_error", "_{registration}")
    script:
        "../scripts/compute_registration_error.py"


rule validate_model:
    wildcard_constraints:
        registration=STANDARD,
    input:
        unpack(get_validation_inputs),
    output:
        validation=res("validation/{model}/{registration}.parquet"),
        model=res("models/{model}/{registration}.npz"),
    params:
        seed=config["study"]["seed"],
        session=SID,
        validation=config["analysis"]["validation"],
        settings=get_model_settings(),
    resources:
        mem_mb=by_attempt(3500),
        runtime=by_attempt(30),
    log:
        log_file("validate_model", "_{model}_{registration}"),
    benchmark:
        benchmark_file("validate_model", "_{model}_{registration}")
    script:
        "../scripts/validate_model.py"


# Every other registration keeps its validation; its models fitted on all images (≈ 2.4 MB each
# at the default scale, nothing reads them) are temporary (`--notemp` keeps them). The
# standard registration's fitted models stay: they are the data set's calibration, for
# fingernail-predict.
use rule validate_model as validate_compared_model with:
    wildcard_constraints:
        registration=PLAN.compared_pattern,
    output:
        validation=res("validation/{model}/{registration}.parquet"),
        model=temp(res("models/{model}/{registration}.npz")),


rule validate_reduced:
    input:
        textures=res("textures/{registration}.npz"),
        session=get_session_json,
    output:
        reduction=res("reduction/{registration}.parquet"),
    params:
        seed=config["study"]["seed"],
        session=SID,
        removed=config["analysis"]["reduction"]["removed_fractions"],
        validation=config["analysis"]["validation"],
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(15),
    log:
        log_file("validate_reduced", "_{registration}"),
    benchmark:
        benchmark_file("validate_reduced", "_{registration}")
    script:
        "../scripts/validate_reduced.py"


rule compute_observability:
    input:
        textures=res("textures/{registration}.npz"),
        session=get_session_json,
    output:
        observability=res("observability/{registration}.parquet"),
    params:
        seed=config["study"]["seed"],
        session=SID,
        removed=config["analysis"]["reduction"]["removed_fractions"],
        matrix=config["analysis"]["observability"]["matrix"],
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("compute_observability", "_{registration}"),
    benchmark:
        benchmark_file("compute_observability", "_{registration}")
    script:
        "../scripts/compute_observability.py"


rule time_models:
    input:
        unpack(get_timing_inputs),
    output:
        timing=res("timing/{registration}.parquet"),
    params:
        seed=config["study"]["seed"],
        session=SID,
        timing=config["analysis"]["timing"],
        max_search_pixels=config["analysis"]["registration"]["max_search_pixels"],
    resources:
        mem_mb=by_attempt(1500),
        runtime=by_attempt(10),
    log:
        log_file("time_models", "_{registration}"),
    benchmark:
        benchmark_file("time_models", "_{registration}")
    script:
        "../scripts/time_models.py"


rule draw_contributions:
    input:
        unpack(get_contribution_inputs),
    output:
        figure=report(res("figures/contributions_{registration}.png"), caption="report/contributions.rst",
                      category="Chapter 4", subcategory="Contribution maps",
                      labels={"data set": "{subject}/{finger}_{led}", "registration": "{registration}"}),
    params:
        session=SID,
    resources:
        mem_mb=by_attempt(1500),
        runtime=by_attempt(10),
    log:
        log_file("draw_contributions", "_{registration}"),
    benchmark:
        benchmark_file("draw_contributions", "_{registration}")
    script:
        "../scripts/draw_contributions.py"


rule compute_tracking:
    input:
        log=res("log.parquet"),
    output:
        tracking=res("tracking.parquet"),
    params:
        tracking=config["analysis"]["tracking"],
    resources:
        mem_mb=by_attempt(1500),
        runtime=by_attempt(10),
    log:
        log_file("compute_tracking"),
    benchmark:
        benchmark_file("compute_tracking")
    script:
        "../scripts/compute_tracking.py"


rule draw_aam_diagnostics:
    input:
        aam=res("aam/{variant}.npz"),
        registration=res("registration/{variant}.parquet"),
        session=get_session_json,
        images=get_session_images,
    output:
        **{key: report(res(f"figures/aam_{{variant}}_{key}.png"), caption="report/aam_diagnostics.rst",
                       category="Chapter 3", subcategory="AAM diagnostics",
                       labels={"data set": "{subject}/{finger}_{led}", "figure": label})
           for key, label in AAM_DIAGNOSTICS.items()},
    params:
        seed=config["study"]["seed"],
    resources:
        mem_mb=by_attempt(1500),
        runtime=by_attempt(10),
    log:
        log_file("draw_aam_diagnostics", "_{variant}"),
    benchmark:
        benchmark_file("draw_aam_diagnostics", "_{variant}")
    script:
        "../scripts/draw_aam_diagnostics.py"


rule diagnose_registration:
    input:
        unpack(get_diagnostics_inputs),
    output:
        table=res("diagnostics/{registration}.parquet"),
        figure=report(res("figures/registration_diagnostics_{registration}.png"),
                      caption="report/registration_diagnostics.rst", category="Chapter 3",
                      subcategory="Registration diagnostics",
                      labels={"data set": "{subject}/{finger}_{led}", "registration": "{registration}"}),
    params:
        truth_dir=get_truth_dir,
        kernel=config["analysis"]["registration_error"],
        title=lambda w: f"{w.subject}/{w.finger}_{w.led}: where the {w.registration} registration loses accuracy",
    resources:
        mem_mb=by_attempt(2500),
        runtime=by_attempt(10),
    log:
        log_file("diagnose_registration", "_{registration}"),
    benchmark:
        benchmark_file("diagnose_registration", "_{registration}")
    script:
        "../scripts/diagnose_registration.py"
