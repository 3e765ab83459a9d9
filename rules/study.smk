# The study across data sets.


rule summarize:
    input:
        registration=session_targets(RES + "/registration/" + STANDARD + ".parquet"),
        regerror=session_targets(RES + "/regerror/" + STANDARD + ".parquet"),
        eigennail=session_targets(RES + "/validation/eigennail/" + STANDARD + ".parquet"),
        baseline=session_targets(RES + "/validation/eigennail_fixedcrop/" + STANDARD + ".parquet"),
    output:
        summary=RESULTS + "/study/summary.parquet",
        csv=RESULTS + "/study/summary.csv",
        figure=RESULTS + "/study/figures/force_rms.png",
    params:
        sessions=[str(s) for s in SESSIONS],
    log:
        "logs/summarize/study.log",
    script:
        "../scripts/summarize.py"
