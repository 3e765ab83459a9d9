# The study across data sets.


rule summarize_study:
    input:
        unpack(get_summary_inputs),
    output:
        summary=study("summary.parquet"),
        csv=study("summary.csv"),
        figure=study("figures/force_rms.png"),
    params:
        sessions=[str(s) for s in SESSIONS],
        models=MODEL_NAMES,
    log:
        "logs/summarize_study/study.log",
    script:
        "../scripts/summarize_study.py"
