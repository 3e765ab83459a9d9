# The study across data sets.


rule summarize_study:
    input:
        unpack(get_summary_inputs),
    output:
        summary=study("summary.parquet"),
        csv=report(study("summary.csv"), caption="report/summary.rst", category="Study"),
        models=study("models.parquet"),
        reduction=study("reduction.parquet"),
        observability=study("observability.parquet"),
        timing=study("timing.parquet"),
        figure=report(study("figures/force_rms.png"), caption="report/force_rms.rst", category="Chapter 3",
                      subcategory="Force prediction"),
        figure_models=report(study("figures/models.png"), caption="report/models.rst", category="Chapter 4",
                             subcategory="Force models"),
        figure_reduction=report(study("figures/reduction.png"), caption="report/reduction.rst",
                                category="Chapter 4", subcategory="Data-set size"),
        figure_observability=report(study("figures/observability.png"), caption="report/observability.rst",
                                    category="Chapter 4", subcategory="Observability"),
        figure_intervals=report(study("figures/intervals.png"), caption="report/intervals.rst",
                                category="Chapter 4", subcategory="Uncertainty"),
        registrations=study("registrations.parquet"),
        registrations_csv=study("registrations.csv"),
        oracle_gap=study("oracle_gap.parquet"),
        outliers=report(study("outliers.csv"), caption="report/outliers.rst", category="Chapter 3",
                        subcategory="Registrations compared"),
        figure_registrations=report(study("figures/registrations.png"), caption="report/registrations.rst",
                                    category="Chapter 3", subcategory="Registrations compared"),
    params:
        sessions=[str(s) for s in PLAN.sessions],
        models=list(PLAN.models),
        registrations=get_registration_summary_params(),
    resources:
        mem_mb=by_attempt(2000),
        runtime=by_attempt(20),
    log:
        log_file("summarize_study", what="study"),
    benchmark:
        benchmark_file("summarize_study", what="study")
    script:
        "../scripts/summarize_study.py"


rule compute_statistics:
    input:
        summary=study("summary.parquet"),
        registrations=study("registrations.parquet"),
        models=study("models.parquet"),
        reduction=study("reduction.parquet"),
        observability=study("observability.parquet"),
        timing=study("timing.parquet"),
        tracking=get_tracking_files,
        controller=[f"{RESULTS}/controller/characterisation.csv"] if SIMULATE else [],
    output:
        table=study("table.parquet"),
        table_csv=report(study("table.csv"), caption="report/table.rst", category="Study"),
        groups=study("statistics/groups.parquet"),
        groups_csv=report(study("statistics/groups.csv"), caption="report/groups.rst", category="Study"),
        anova=study("statistics/anova.parquet"),
        anova_csv=report(study("statistics/anova.csv"), caption="report/anova.rst", category="Study"),
        tukey=study("statistics/tukey.parquet"),
        tukey_csv=report(study("statistics/tukey.csv"), caption="report/tukey.rst", category="Study"),
        findings=report(study("findings.md"), caption="report/findings.rst", category="Study"),
        reference=report(study("reference.csv"), caption="report/reference.rst", category="Study"),
    params:
        sessions=[str(s) for s in PLAN.sessions],
        comparisons=[c.name for c in PLAN.comparisons()],
        study_name=config["study"]["name"],
    resources:
        mem_mb=by_attempt(2000),
        runtime=by_attempt(20),
    log:
        log_file("compute_statistics", what="study"),
    benchmark:
        benchmark_file("compute_statistics", what="study")
    script:
        "../scripts/compute_statistics.py"


rule draw_comparisons:
    input:
        table=study("table.parquet"),
    output:
        # one job for every figure; a directory so that each figure has its own caption in the
        # report (the pattern's wildcards render rules/report/comparison.rst per figure)
        figures=report(directory(study(COMPARISON_FIGURES)), patterns=["chapter{chapter}/{comparison}.png"],
                       caption="report/comparison.rst", category="Chapter {chapter}", subcategory="Comparisons",
                       labels={"comparison": "{comparison}"}),
    params:
        comparisons=get_comparison_captions(),
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("draw_comparisons", what="study"),
    benchmark:
        benchmark_file("draw_comparisons", what="study")
    script:
        "../scripts/draw_comparisons.py"


rule characterize_controller:
    input:
        identification=get_rig_identification,
    output:
        table=report(f"{RESULTS}/controller/characterisation.csv", caption="report/controller.rst",
                     category="Chapter 2", subcategory="Controller"),
        figures=[report(f"{RESULTS}/controller/{name}", caption="report/controller_figure.rst",
                        category="Chapter 2", subcategory="Controller", labels={"figure": name})
                 for name in CONTROLLER_FILES if name.endswith(".png")],
        tables=[f"{RESULTS}/controller/{name}" for name in CONTROLLER_FILES if name.endswith(".parquet")],
    params:
        seed=config["study"]["seed"],
        simulation=config.get("simulation", {}),
    resources:
        mem_mb=by_attempt(1500),
        runtime=by_attempt(30),
    log:
        log_file("characterize_controller", what="controller"),
    benchmark:
        benchmark_file("characterize_controller", what="controller")
    script:
        "../scripts/characterize_controller.py"
