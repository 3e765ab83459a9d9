# Evaluation per data set: registration error, and every configured force model validated
# over repeated random splits on every configured registration; then, on the standard
# registration, reduction, observability, timing, maps and diagnostics.


# Each registration in one job: its textures, its registration error (eqs 3.8–3.9) and its force
# models validated over repeated random splits — the textures sampled once and the models
# validated in turn, one job start-up (≈ 1 s of imports) instead of one per step and model.
# Changing one model's settings therefore revalidates every model of the registration (≈ 3 min
# on the standard registration of a default data set). Textures (≈ 0.25 GB per registration
# and data set at the default scale) are temporary: deleted once everything that reads them
# (for the standard also timing, reduction, observability, contribution maps and diagnostics;
# the oracle's in the diagnostics) is written; `--notemp` keeps them. The compared AAM
# variants' are not written at all.
#
# The standard registration validates every configured model and keeps their fits on all
# images: they are the data set's calibration, for fingernail-predict.
rule evaluate_registration:
    wildcard_constraints:
        registration=STANDARD,
    input:
        unpack(get_evaluation_inputs),
    output:
        **evaluation_outputs(PLAN.models),
    params:
        **evaluation_params(PLAN.models),
    resources:
        mem_mb=by_attempt(3500),
        runtime=by_attempt(60),
    log:
        log_file("evaluate_registration", "_{registration}"),
    benchmark:
        benchmark_file("evaluate_registration", "_{registration}")
    script:
        "../scripts/evaluate_registration.py"


# Every other AAM variant: `analysis.variant_models`, their fits on all images temporary (≈ 2.4 MB
# each at the default scale; nothing reads them), their textures not written (no later rule reads
# them either).
# Each also times its own chain, registration + prediction per image (§3.7), in the same job.
use rule evaluate_registration as evaluate_compared_variant with:
    wildcard_constraints:
        registration=PLAN.compared_variant_pattern,
    output:
        **evaluation_outputs(PLAN.compared_models(on_variants=True), temporary_models=True, textures=False),
        timing=res("timing/{registration}.parquet"),
    params:
        **evaluation_params(PLAN.compared_models(on_variants=True)),
        timing=config["analysis"]["timing"],
        max_search_pixels=config["analysis"]["registration"]["max_search_pixels"],
    resources:
        mem_mb=by_attempt(3500),
        runtime=by_attempt(30),


# The prior methods, Convert Sides and the oracle: the same, without the AAM-parameter models
# (they have no AAM parameters).
use rule evaluate_compared_variant as evaluate_compared_method with:
    wildcard_constraints:
        registration=PLAN.compared_method_pattern,
    output:
        **evaluation_outputs(PLAN.compared_models(on_variants=False), temporary_models=True),
    params:
        **evaluation_params(PLAN.compared_models(on_variants=False)),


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
        variance_kept=config["analysis"]["validation"]["variance_kept"],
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
        landmarks=res("landmarks/{variant}.parquet"),
        refined_landmarks=res("landmarks/refined/{variant}.parquet"),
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
