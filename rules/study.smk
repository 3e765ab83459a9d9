# The study across data sets.


rule summarize_study:
    input:
        unpack(get_summary_inputs),
    output:
        summary=study("summary.parquet"),
        csv=study("summary.csv"),
        models=study("models.parquet"),
        reduction=study("reduction.parquet"),
        observability=study("observability.parquet"),
        timing=study("timing.parquet"),
        figure=study("figures/force_rms.png"),
        figure_models=study("figures/models.png"),
        figure_reduction=study("figures/reduction.png"),
        figure_observability=study("figures/observability.png"),
        registrations=study("registrations.parquet"),
        registrations_csv=study("registrations.csv"),
        oracle_gap=study("oracle_gap.parquet"),
        figure_registrations=study("figures/registrations.png"),
    params:
        sessions=[str(s) for s in SESSIONS],
        models=MODEL_NAMES,
        registrations={r: {"sessions": [str(s) for s in registration_sessions(r)], "models": models_for(r)}
                       for r in registrations()},
    log:
        "logs/summarize_study/study.log",
    script:
        "../scripts/summarize_study.py"
