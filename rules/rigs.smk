# The maglev rig against a fixed force sensor, same simulated people: each data set recorded on
# both rigs, compared by images per hour, grid coverage, tracking error and EigenNail's error at
# equal session time (oracle registration). `snakemake -j2 compare_rigs`; not part of `all`
# (it simulates its own sessions).


rule compare_rigs_on:
    output:
        row=f"{RESULTS}/rig_comparison/points/{{subject}}/{{finger}}_{{led}}.parquet",
    params:
        seed=config["study"]["seed"],
        simulation=full_grid_simulation(config.get("simulation", {})),
        n_splits=config["rig_comparison"]["n_splits"],
    resources:
        mem_mb=by_attempt(2000),
        runtime=by_attempt(60),
    log:
        log_file("compare_rigs_on"),
    benchmark:
        benchmark_file("compare_rigs_on")
    script:
        "../scripts/compare_rigs_on.py"


rule summarize_rig_comparison:
    input:
        rows=get_rig_comparison_points,
    output:
        table=report(f"{RESULTS}/rig_comparison/rigs.csv", caption="report/rig_comparison.rst",
                     category="Simulation", subcategory="Maglev vs fixed sensor"),
        tests=report(f"{RESULTS}/rig_comparison/paired_tests.csv", caption="report/rig_comparison.rst",
                     category="Simulation", subcategory="Maglev vs fixed sensor"),
        figure=report(f"{RESULTS}/rig_comparison/figures/rigs.png", caption="report/rig_comparison.rst",
                      category="Simulation", subcategory="Maglev vs fixed sensor"),
    resources:
        mem_mb=by_attempt(1000),
        runtime=by_attempt(10),
    log:
        log_file("summarize_rig_comparison", what="rigs"),
    benchmark:
        benchmark_file("summarize_rig_comparison", what="rigs")
    script:
        "../scripts/summarize_rig_comparison.py"
